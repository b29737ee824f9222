// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "ffv1_codec.h"

#include <cstring>
#include <string>

#ifdef TS_HAVE_FFMPEG
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libavutil/opt.h>
#include <libavutil/pixdesc.h>
}

#include "timeslice/core/internal/libav.h"
#endif

namespace timeslice::core::internal {

#ifdef TS_HAVE_FFMPEG

namespace {

using av::CodecPtr;
using av::errorText;
using av::FramePtr;
using av::PacketPtr;

/// Bayer is stored as its mosaic in grey (rearranged into colour planes,
/// see planeRow()): lossless, bit-exact, and the demosaicing stays a
/// viewing choice. BGR goes through FFV1's RGB mode
/// (BGR0 in memory, the fourth byte unused).
AVPixelFormat avFormat(PixelFormat format)
{
	return format == PixelFormat::Bgr8 ? AV_PIX_FMT_BGR0 : AV_PIX_FMT_GRAY8;
}

/// The Bayer plane layout: the four colour sites (even/odd row x even/odd
/// column) as four sub-images tiled 2x2 in a picture of the same size. Each
/// sub-image is one colour, smooth where the scene is, so FFV1's predictor
/// works on it; the mosaic interleaved as grey alternates colours every
/// pixel and hardly compresses. A permutation: lossless, the exact mosaic
/// comes back. Mosaic row y is plane row planeRow(y), its even columns go to
/// the left half and its odd columns to the right half.
int planeRow(int y, int height)
{
	return (y & 1) ? (height + 1) / 2 + y / 2 : y / 2;
}

void mosaicToPlanes(const std::uint8_t *src, std::uint8_t *dst, int width)
{
	const int left = (width + 1) / 2;
	for (int x = 0; x < left; ++x)
		dst[x] = src[2 * x];
	for (int x = 0; x < width / 2; ++x)
		dst[left + x] = src[2 * x + 1];
}

void planesToMosaic(const std::uint8_t *src, std::uint8_t *dst, int width)
{
	const int left = (width + 1) / 2;
	for (int x = 0; x < left; ++x)
		dst[2 * x] = src[x];
	for (int x = 0; x < width / 2; ++x)
		dst[2 * x + 1] = src[left + x];
}

/// Copies packed frame rows into \p frame (BGR8 widened to BGR0, Bayer
/// rearranged into its colour planes).
void toFrame(PixelFormat format, int width, int height, const std::uint8_t *src, AVFrame &frame)
{
	const auto w = static_cast<std::size_t>(width);
	if (format == PixelFormat::BayerRggb8) {
		for (int y = 0; y < height; ++y)
			mosaicToPlanes(src + static_cast<std::size_t>(y) * w,
			               frame.data[0] +
			                       static_cast<std::ptrdiff_t>(planeRow(y, height)) *
			                               frame.linesize[0],
			               width);
		return;
	}
	for (int y = 0; y < height; ++y) {
		std::uint8_t *dst =
		        frame.data[0] + static_cast<std::ptrdiff_t>(y) * frame.linesize[0];
		if (format == PixelFormat::Bgr8) {
			const std::uint8_t *row = src + static_cast<std::size_t>(y) * w * 3;
			for (std::size_t x = 0; x < w; ++x) {
				dst[4 * x] = row[3 * x];
				dst[4 * x + 1] = row[3 * x + 1];
				dst[4 * x + 2] = row[3 * x + 2];
				dst[4 * x + 3] = 0;
			}
		} else {
			std::memcpy(dst, src + static_cast<std::size_t>(y) * w, w);
		}
	}
}

void fromFrame(PixelFormat format, int width, int height, const AVFrame &frame, std::uint8_t *out)
{
	const auto w = static_cast<std::size_t>(width);
	if (format == PixelFormat::BayerRggb8) {
		for (int y = 0; y < height; ++y)
			planesToMosaic(frame.data[0] +
			                       static_cast<std::ptrdiff_t>(planeRow(y, height)) *
			                               frame.linesize[0],
			               out + static_cast<std::size_t>(y) * w, width);
		return;
	}
	for (int y = 0; y < height; ++y) {
		const std::uint8_t *src =
		        frame.data[0] + static_cast<std::ptrdiff_t>(y) * frame.linesize[0];
		if (format == PixelFormat::Bgr8) {
			std::uint8_t *row = out + static_cast<std::size_t>(y) * w * 3;
			for (std::size_t x = 0; x < w; ++x) {
				row[3 * x] = src[4 * x];
				row[3 * x + 1] = src[4 * x + 1];
				row[3 * x + 2] = src[4 * x + 2];
			}
		} else {
			std::memcpy(out + static_cast<std::size_t>(y) * w, src, w);
		}
	}
}

} // namespace

struct Ffv1Encoder::Impl {
	PixelFormat format = PixelFormat::Mono8;
	int width = 0;
	int height = 0;
	CodecPtr context;
	FramePtr frame;
	PacketPtr packet;
};

bool ffv1Available()
{
	return avcodec_find_encoder(AV_CODEC_ID_FFV1) != nullptr &&
	       avcodec_find_decoder(AV_CODEC_ID_FFV1) != nullptr;
}

Ffv1Encoder::Ffv1Encoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{}
Ffv1Encoder::~Ffv1Encoder() = default;

Result<std::unique_ptr<Ffv1Encoder>> Ffv1Encoder::create(PixelFormat format, int width, int height,
                                                         const Ffv1Options &options)
{
	// Versions 0 and 1 carry their whole configuration in each key frame;
	// version 2 and 3 keep it in the stream's extradata, which a store of
	// bare packets would have to carry beside them.
	if (options.version != 0 && options.version != 1)
		return makeError(ErrorCode::InvalidArgument,
		                 "FFV1 version " + std::to_string(options.version) +
		                         " is not supported by the frame store (0 or 1)");
	if (options.contextModel != 0 && options.contextModel != 1)
		return makeError(ErrorCode::InvalidArgument,
		                 "FFV1 context model " + std::to_string(options.contextModel) +
		                         " is out of range (0 or 1)");
	if (options.coder != "rice" && options.coder != "range_def")
		return makeError(ErrorCode::InvalidArgument,
		                 "FFV1 coder '" + options.coder + "' is unknown (rice, range_def)");
	const AVCodec *codec = avcodec_find_encoder(AV_CODEC_ID_FFV1);
	if (!codec)
		return makeError(ErrorCode::Unsupported, "libavcodec was built without FFV1");
	auto impl = std::make_unique<Impl>();
	impl->format = format;
	impl->width = width;
	impl->height = height;
	impl->context.reset(avcodec_alloc_context3(codec));
	impl->frame.reset(av_frame_alloc());
	impl->packet.reset(av_packet_alloc());
	if (!impl->context || !impl->frame || !impl->packet)
		return makeError(ErrorCode::IoError, "FFV1: out of memory");
	AVCodecContext &c = *impl->context;
	c.width = width;
	c.height = height;
	c.pix_fmt = avFormat(format);
	c.time_base = AVRational { 1, 1000 };
	// Every packet a key frame: each decodes alone, so a frame read back
	// never depends on its neighbours, and a torn last packet costs only
	// itself. One thread and one slice: the bytes do not depend on the
	// machine.
	c.gop_size = 1;
	c.level = options.version;
	c.thread_count = 1;
	c.flags |= AV_CODEC_FLAG_BITEXACT;
	av_opt_set_int(c.priv_data, "context", options.contextModel, 0);
	av_opt_set(c.priv_data, "coder", options.coder.c_str(), 0);
	if (const int err = avcodec_open2(&c, codec, nullptr); err < 0)
		return makeError(ErrorCode::InvalidArgument,
		                 "FFV1 encoder for " + std::string(pixelFormatName(format)) + " " +
		                         std::to_string(width) + "x" + std::to_string(height) +
		                         " did not open (" + errorText(err) + ")");
	AVFrame &f = *impl->frame;
	f.format = c.pix_fmt;
	f.width = width;
	f.height = height;
	if (const int err = av_frame_get_buffer(&f, 0); err < 0)
		return makeError(ErrorCode::IoError, "FFV1: frame buffer (" + errorText(err) + ")");
	return std::unique_ptr<Ffv1Encoder>(new Ffv1Encoder(std::move(impl)));
}

Result<void> Ffv1Encoder::encode(const std::uint8_t *data, std::vector<std::uint8_t> &packet)
{
	Impl &s = *impl_;
	if (const int err = av_frame_make_writable(s.frame.get()); err < 0)
		return makeError(ErrorCode::IoError, "FFV1: frame buffer (" + errorText(err) + ")");
	toFrame(s.format, s.width, s.height, data, *s.frame);
	if (const int err = avcodec_send_frame(s.context.get(), s.frame.get()); err < 0)
		return makeError(ErrorCode::InvalidData,
		                 "FFV1 encoder refused a frame (" + errorText(err) + ")");
	if (const int err = avcodec_receive_packet(s.context.get(), s.packet.get()); err < 0)
		return makeError(ErrorCode::InvalidData,
		                 "FFV1 encoder gave no packet for a frame (" + errorText(err) +
		                         ")");
	packet.assign(s.packet->data, s.packet->data + s.packet->size);
	av_packet_unref(s.packet.get());
	return {};
}

Result<void> ffv1Decode(PixelFormat format, int width, int height, const std::uint8_t *data,
                        std::size_t size, std::uint8_t *out)
{
	const AVCodec *codec = avcodec_find_decoder(AV_CODEC_ID_FFV1);
	if (!codec)
		return makeError(ErrorCode::Unsupported, "libavcodec was built without FFV1");
	CodecPtr context(avcodec_alloc_context3(codec));
	FramePtr frame(av_frame_alloc());
	PacketPtr packet(av_packet_alloc());
	if (!context || !frame || !packet)
		return makeError(ErrorCode::IoError, "FFV1: out of memory");
	// FFV1 leaves the picture size to the container: here, the manifest.
	context->width = width;
	context->height = height;
	context->thread_count = 1;
	if (const int err = avcodec_open2(context.get(), codec, nullptr); err < 0)
		return makeError(ErrorCode::IoError,
		                 "FFV1 decoder did not open (" + errorText(err) + ")");
	if (const int err = av_new_packet(packet.get(), static_cast<int>(size)); err < 0)
		return makeError(ErrorCode::IoError,
		                 "FFV1: out of memory (" + errorText(err) + ")");
	std::memcpy(packet->data, data, size);
	packet->flags |= AV_PKT_FLAG_KEY;
	if (const int err = avcodec_send_packet(context.get(), packet.get()); err < 0)
		return makeError(ErrorCode::InvalidData,
		                 "FFV1 packet does not decode (" + errorText(err) + ")");
	if (const int err = avcodec_receive_frame(context.get(), frame.get()); err < 0)
		return makeError(ErrorCode::InvalidData,
		                 "FFV1 packet gave no frame (" + errorText(err) + ")");
	const AVPixelFormat expected =
	        format == PixelFormat::Bgr8 ? AV_PIX_FMT_0RGB32 : AV_PIX_FMT_GRAY8;
	if (frame->format != expected || frame->width != width || frame->height != height) {
		const char *name = av_get_pix_fmt_name(static_cast<AVPixelFormat>(frame->format));
		return makeError(ErrorCode::InvalidData,
		                 "FFV1 packet decodes to " + std::to_string(frame->width) + "x" +
		                         std::to_string(frame->height) + " " +
		                         std::string(name ? name : "?") + ", the manifest says " +
		                         std::string(pixelFormatName(format)) + " " +
		                         std::to_string(width) + "x" + std::to_string(height));
	}
	fromFrame(format, width, height, *frame, out);
	return {};
}

#else

struct Ffv1Encoder::Impl {
};

bool ffv1Available()
{
	return false;
}

Ffv1Encoder::Ffv1Encoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{}
Ffv1Encoder::~Ffv1Encoder() = default;

Result<std::unique_ptr<Ffv1Encoder>> Ffv1Encoder::create(PixelFormat, int, int, const Ffv1Options &)
{
	return makeError(ErrorCode::Unsupported,
	                 "frame storage 'ffv1' needs FFmpeg's libavcodec, which this build "
	                 "does not have (use codec raw)");
}

Result<void> Ffv1Encoder::encode(const std::uint8_t *, std::vector<std::uint8_t> &)
{
	return makeError(ErrorCode::Unsupported, "FFV1: not in this build");
}

Result<void> ffv1Decode(PixelFormat, int, int, const std::uint8_t *, std::size_t, std::uint8_t *)
{
	return makeError(ErrorCode::Unsupported,
	                 "frame storage 'ffv1' needs FFmpeg's libavcodec, which this build "
	                 "does not have");
}

#endif

} // namespace timeslice::core::internal
