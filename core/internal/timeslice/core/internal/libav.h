// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// FFmpeg's objects owned by std::unique_ptr, and its error codes as text:
// the one copy that core (the FFV1 frame store, audio alignment), capture
// (the file backend), effects (the clip writer) and the timeslice program
// (take export, import, the minterpolate peer) share. Private to the
// project (target timeslice_core_internal), and only for builds with
// FFmpeg (TS_HAVE_FFMPEG).
#pragma once

#include <memory>
#include <string>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

namespace timeslice::core::internal::av {

/// Closes a demuxer opened with avformat_open_input().
struct InputCloser {
	void operator()(AVFormatContext *c) const { avformat_close_input(&c); }
};
/// Closes a muxer's file (when it was opened) and frees the muxer.
struct OutputCloser {
	void operator()(AVFormatContext *c) const
	{
		if (c->pb)
			avio_closep(&c->pb);
		avformat_free_context(c);
	}
};
struct CodecFreer {
	void operator()(AVCodecContext *c) const { avcodec_free_context(&c); }
};
struct FrameFreer {
	void operator()(AVFrame *f) const { av_frame_free(&f); }
};
struct PacketFreer {
	void operator()(AVPacket *p) const { av_packet_free(&p); }
};
struct SwsFreer {
	void operator()(SwsContext *c) const { sws_freeContext(c); }
};
struct SwrFreer {
	void operator()(SwrContext *c) const { swr_free(&c); }
};

using InputPtr = std::unique_ptr<AVFormatContext, InputCloser>;
using OutputPtr = std::unique_ptr<AVFormatContext, OutputCloser>;
using CodecPtr = std::unique_ptr<AVCodecContext, CodecFreer>;
using FramePtr = std::unique_ptr<AVFrame, FrameFreer>;
using PacketPtr = std::unique_ptr<AVPacket, PacketFreer>;
using SwsPtr = std::unique_ptr<SwsContext, SwsFreer>;
using SwrPtr = std::unique_ptr<SwrContext, SwrFreer>;

/// FFmpeg's text for the error code \p code (a negative AVERROR).
inline std::string errorText(int code)
{
	char text[AV_ERROR_MAX_STRING_SIZE] = {};
	av_strerror(code, text, sizeof(text));
	return text;
}

} // namespace timeslice::core::internal::av
