// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The protocol's FFmpeg peer: libavfilter's minterpolate (mi_mode=mci,
// mc_mode=aobmc, me_mode=bidir, vsbmc=1) run in-process on the pair.
#include "minterpolate_peer.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

extern "C" {
#include <libavfilter/avfilter.h>
#include <libavfilter/buffersink.h>
#include <libavfilter/buffersrc.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libavutil/mem.h>
#include <libavutil/opt.h>
}

#include "timeslice/core/internal/libav.h"

namespace timeslice::app {

namespace {

std::unexpected<core::Error> avError(const std::string &what, int code)
{
	return core::makeError(core::ErrorCode::InvalidData,
	                       "minterpolate: " + what + ": " +
	                               core::internal::av::errorText(code));
}

struct GraphDeleter {
	void operator()(AVFilterGraph *g) const { avfilter_graph_free(&g); }
};
struct InOutDeleter {
	void operator()(AVFilterInOut *io) const { avfilter_inout_free(&io); }
};
using core::internal::av::FramePtr;

/// The positions minterpolate can make: t = i / n for n up to this.
constexpr int kMaxDenominator = 12;

/// A BGR image as a packed BGR24 frame. minterpolate takes planar YUV only:
/// the graph converts to and from it as FFmpeg's command line does (the
/// format negotiation inserts the same scale filters), so the peer sees the
/// images exactly as `ffmpeg -i frame%d.png -vf minterpolate=...` would.
FramePtr toFrame(const cv::Mat &bgr, int64_t pts)
{
	FramePtr f(av_frame_alloc());
	if (!f)
		return nullptr;
	f->format = AV_PIX_FMT_BGR24;
	f->width = bgr.cols;
	f->height = bgr.rows;
	f->pts = pts;
	if (av_frame_get_buffer(f.get(), 0) < 0)
		return nullptr;
	for (int y = 0; y < bgr.rows; ++y)
		std::memcpy(f->data[0] + static_cast<ptrdiff_t>(y) * f->linesize[0], bgr.ptr(y),
		            static_cast<size_t>(bgr.cols) * 3);
	return f;
}

cv::Mat fromFrame(const AVFrame &f)
{
	cv::Mat bgr(f.height, f.width, CV_8UC3);
	for (int y = 0; y < f.height; ++y)
		std::memcpy(bgr.ptr(y), f.data[0] + static_cast<ptrdiff_t>(y) * f.linesize[0],
		            static_cast<size_t>(f.width) * 3);
	return bgr;
}

class MinterpolatePeer : public Method
{
public:
	std::string name() const override { return "minterpolate"; }

	core::Result<void> prepare(const cv::Mat &a, const cv::Mat &b) override
	{
		a_ = a;
		b_ = b;
		made_.clear();
		return {};
	}

	core::Result<cv::Mat> render(double t) override
	{
		if (!(t > 0.0 && t < 1.0))
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "minterpolate: t must lie strictly between 0 and 1");
		int n = 2;
		while (n <= kMaxDenominator && std::abs(t * n - std::round(t * n)) > 1e-6)
			++n;
		if (n > kMaxDenominator)
			return core::makeError(core::ErrorCode::InvalidArgument,
			                       "minterpolate: t = " + std::to_string(t) +
			                               " is not i/n with n <= 12");
		if (!made_.contains(n)) {
			auto frames = run(n);
			if (!frames)
				return std::unexpected(frames.error());
			made_[n] = std::move(*frames);
		}
		return made_[n][std::lround(t * n) - 1].clone();
	}

private:
	/// Feeds A, A, B, B at one frame a second (minterpolate estimates the
	/// motion between its second and third frame and wants neighbours on
	/// both sides) and returns the n - 1 output frames between the second
	/// and the third, made at n frames a second: frame i - 1 is at t = i / n.
	core::Result<std::vector<cv::Mat>> run(int n)
	{
		std::unique_ptr<AVFilterGraph, GraphDeleter> graph(avfilter_graph_alloc());
		if (!graph)
			return avError("cannot allocate a filter graph", AVERROR(ENOMEM));
		char args[256];
		std::snprintf(args, sizeof(args),
		              "video_size=%dx%d:pix_fmt=%d:time_base=1/1:frame_rate=1/1:"
		              "pixel_aspect=1/1",
		              a_.cols, a_.rows, static_cast<int>(AV_PIX_FMT_BGR24));
		AVFilterContext *source = nullptr, *sink = nullptr;
		if (int r = avfilter_graph_create_filter(&source, avfilter_get_by_name("buffer"),
		                                         "in", args, nullptr, graph.get());
		    r < 0)
			return avError("buffer source", r);
		if (int r = avfilter_graph_create_filter(&sink, avfilter_get_by_name("buffersink"),
		                                         "out", nullptr, nullptr, graph.get());
		    r < 0)
			return avError("buffer sink", r);
		const enum AVPixelFormat formats[] = { AV_PIX_FMT_BGR24, AV_PIX_FMT_NONE };
		if (int r = av_opt_set_int_list(sink, "pix_fmts", formats, AV_PIX_FMT_NONE,
		                                AV_OPT_SEARCH_CHILDREN);
		    r < 0)
			return avError("sink format", r);

		std::unique_ptr<AVFilterInOut, InOutDeleter> outputs(avfilter_inout_alloc());
		std::unique_ptr<AVFilterInOut, InOutDeleter> inputs(avfilter_inout_alloc());
		if (!outputs || !inputs)
			return avError("cannot allocate graph ends", AVERROR(ENOMEM));
		outputs->name = av_strdup("in");
		outputs->filter_ctx = source;
		inputs->name = av_strdup("out");
		inputs->filter_ctx = sink;
		const std::string filter = "minterpolate=fps=" + std::to_string(n) +
		                           ":mi_mode=mci:mc_mode=aobmc:me_mode=bidir:vsbmc=1";
		AVFilterInOut *in = inputs.release(), *out = outputs.release();
		const int parsed =
		        avfilter_graph_parse_ptr(graph.get(), filter.c_str(), &in, &out, nullptr);
		avfilter_inout_free(&in);
		avfilter_inout_free(&out);
		if (parsed < 0)
			return avError(filter, parsed);
		if (int r = avfilter_graph_config(graph.get(), nullptr); r < 0)
			return avError("graph configuration", r);

		const cv::Mat *feed[4] = { &a_, &a_, &b_, &b_ };
		for (int k = 0; k < 4; ++k) {
			FramePtr frame = toFrame(*feed[k], k);
			if (!frame)
				return avError("cannot allocate a frame", AVERROR(ENOMEM));
			if (int r = av_buffersrc_add_frame(source, frame.get()); r < 0)
				return avError("sending a frame", r);
		}
		if (int r = av_buffersrc_add_frame(source, nullptr); r < 0)
			return avError("ending the input", r);

		// Frame i sits at 1 + i / n seconds: pts n + i in units of 1/n.
		const AVRational base = av_buffersink_get_time_base(sink);
		std::vector<cv::Mat> between(n - 1);
		FramePtr frame(av_frame_alloc());
		if (!frame)
			return avError("cannot allocate a frame", AVERROR(ENOMEM));
		for (;;) {
			const int r = av_buffersink_get_frame(sink, frame.get());
			if (r == AVERROR_EOF)
				break;
			if (r < 0)
				return avError("receiving a frame", r);
			const double i = (static_cast<double>(frame->pts) * av_q2d(base) - 1.0) * n;
			const long k = std::lround(i);
			if (std::abs(i - k) < 0.25 && k >= 1 && k < n)
				between[k - 1] = fromFrame(*frame);
			av_frame_unref(frame.get());
		}
		for (int k = 1; k < n; ++k)
			if (between[k - 1].empty())
				return core::makeError(core::ErrorCode::InvalidData,
				                       "minterpolate: no output frame at t = " +
				                               std::to_string(k) + "/" +
				                               std::to_string(n));
		return between;
	}

	cv::Mat a_, b_;
	std::map<int, std::vector<cv::Mat>> made_; ///< Frames by n, for this pair.
};

} // namespace

std::unique_ptr<Method> makeMinterpolatePeer()
{
	return std::make_unique<MinterpolatePeer>();
}

} // namespace timeslice::app
