// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// MP4 (H.264 + AAC), MOV (ProRes 422 HQ + PCM) and MKV (FFV1 + FLAC)
// through libavcodec and libavformat.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "clip_writer_internal.h"

#ifdef TS_HAVE_FFMPEG
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/dict.h>
#include <libavutil/error.h>
#include <libavutil/frame.h>
#include <libavutil/opt.h>
}

#include "timeslice/core/internal/libav.h"
#endif

namespace timeslice::effects::internal {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;

#ifdef TS_HAVE_FFMPEG

namespace {

using core::internal::av::CodecPtr;
using core::internal::av::errorText;
using core::internal::av::FramePtr;
using core::internal::av::OutputPtr;
using core::internal::av::PacketPtr;

/// The encoders and muxer of one container format.
struct Codecs {
	const char *video;
	const char *audio;
	const char *muxer;
};

Codecs codecsOf(ClipFormat format)
{
	switch (format) {
	case ClipFormat::Mp4H264:
		return { "libx264", "aac", "mp4" };
	case ClipFormat::MovProRes:
		return { "prores_ks", "pcm_s24le", "mov" };
	default:
		return { "ffv1", "flac", "matroska" };
	}
}

/// Audio samples per frame for the encoders that leave it to the caller (PCM).
constexpr int kPcmChunk = 1024;
/// AAC bit rate per channel, bits per second.
constexpr std::int64_t kAacBitsPerChannel = 96000;
/// FFV1 slices: fixed, so the bytes do not depend on the thread count.
constexpr int kFfv1Slices = 4;

/// BT.709 luma weights of R', G' and B'.
constexpr float kKr = 0.2126f;
constexpr float kKb = 0.0722f;
constexpr float kKg = 1.0f - kKr - kKb;

/// Writes \p bgr (CV_32FC3, values in [0, 1]) into \p f's planes as
/// limited-range BT.709 YCbCr of \p bits per sample (Sample: uint8_t for 8,
/// uint16_t for 10), each code rounded to nearest. Chroma is halved
/// horizontally, co-sited with the even luma columns (filter [1 2 1] / 4,
/// edges replicated), and with \p halfHeight vertically too, sited between
/// two rows (their mean): H.264's and ProRes's usual siting ("left").
/// libswscale is not used for this: its 16-bit and float RGB inputs come
/// out with luma 2 codes in 1024 too high (FFmpeg 5.1).
template <typename Sample>
void writeYcbcr(const cv::Mat &bgr, int bits, bool halfHeight, cv::Mat &ycc, AVFrame &f)
{
	const float scale = static_cast<float>(1 << (bits - 8));
	const float yOffset = 16.0f * scale, yRange = 219.0f * scale;
	const float cMid = 128.0f * scale, cRange = 224.0f * scale;
	const float maxCode = static_cast<float>((1 << bits) - 1);
	// Y' = Kr R' + Kg G' + Kb B'; Cb' = (B' - Y') / (2 (1 - Kb));
	// Cr' = (R' - Y') / (2 (1 - Kr)). A plain loop rather than
	// cv::transform, whose CPU-dispatched kernels could round differently
	// from machine to machine.
	const float cbScale = 0.5f / (1.0f - kKb), crScale = 0.5f / (1.0f - kKr);
	ycc.create(bgr.size(), CV_32FC3);
	for (int y = 0; y < bgr.rows; ++y) {
		const auto *src = bgr.ptr<cv::Vec3f>(y);
		auto *dst = ycc.ptr<cv::Vec3f>(y);
		for (int x = 0; x < bgr.cols; ++x) {
			const float b = src[x][0], g = src[x][1], r = src[x][2];
			const float luma = kKr * r + kKg * g + kKb * b;
			dst[x] = cv::Vec3f(luma, cbScale * (b - luma), crScale * (r - luma));
		}
	}
	const int w = bgr.cols, h = bgr.rows, chromaWidth = (w + 1) / 2;
	auto code = [&](float v) {
		return static_cast<Sample>(std::clamp(std::floor(v + 0.5f), 0.0f, maxCode));
	};
	auto planeRow = [&](int plane, int y) {
		return reinterpret_cast<Sample *>(f.data[plane] + static_cast<std::ptrdiff_t>(y) *
		                                                          f.linesize[plane]);
	};
	for (int y = 0; y < h; ++y) {
		const auto *row = ycc.ptr<cv::Vec3f>(y);
		Sample *dst = planeRow(0, y);
		for (int x = 0; x < w; ++x)
			dst[x] = code(yOffset + yRange * row[x][0]);
	}
	// Chroma component ch of row y, filtered at the even columns.
	auto filtered = [&](int y, int ch, int x) {
		const auto *row = ycc.ptr<cv::Vec3f>(y);
		const int c = 2 * x, l = std::max(c - 1, 0), r = std::min(c + 1, w - 1);
		return 0.25f * (row[l][ch] + 2.0f * row[c][ch] + row[r][ch]);
	};
	const int chromaHeight = halfHeight ? (h + 1) / 2 : h;
	for (int y = 0; y < chromaHeight; ++y) {
		Sample *cb = planeRow(1, y), *cr = planeRow(2, y);
		for (int x = 0; x < chromaWidth; ++x) {
			float u, v;
			if (halfHeight) {
				const int a = 2 * y, b = std::min(2 * y + 1, h - 1);
				u = 0.5f * (filtered(a, 1, x) + filtered(b, 1, x));
				v = 0.5f * (filtered(a, 2, x) + filtered(b, 2, x));
			} else {
				u = filtered(y, 1, x);
				v = filtered(y, 2, x);
			}
			cb[x] = code(cMid + cRange * u);
			cr[x] = code(cMid + cRange * v);
		}
	}
}

/// \p x clipped to [-1, 1] and rounded to 24 bits, in the upper 24 bits of
/// an int32 (FFmpeg's S32 convention, which pcm_s24le and 24-bit FLAC take).
std::int32_t toS24(float x)
{
	const float clipped = std::isnan(x) ? 0.0f : std::clamp(x, -1.0f, 1.0f);
	return static_cast<std::int32_t>(std::lround(static_cast<double>(clipped) * 8388607.0)) *
	       256;
}

class VideoWriter final : public ClipWriter
{
public:
	static core::Result<std::unique_ptr<ClipWriter>> open(const fs::path &output,
	                                                      ClipFormat format,
	                                                      const ClipSpec &spec,
	                                                      const AudioClip *audio);

	~VideoWriter() override { discard(); }

	core::Result<void> write(const cv::Mat &frame) override;
	core::Result<void> finish() override;
	int framesWritten() const override { return frames_; }

private:
	VideoWriter() = default;

	core::Result<void> openAudioEncoder(const AVCodec &codec);
	core::Result<void> start(int type);
	void fillPicture(const cv::Mat &frame);
	core::Result<void> encode(AVCodecContext &encoder, AVStream &stream, const AVFrame *frame,
	                          const char *what);
	core::Result<void> encodeAudio(std::int64_t until);
	core::Result<void> checkAudioDuration(int frames) const;

	/// Discards everything written and returns \p code with \p message
	/// (prefixed with the output's name); the writer refuses any more work.
	core::Result<void> fail(ErrorCode code, const std::string &message);
	/// As fail(), with \p error as it is.
	core::Result<void> abandon(core::Error error);
	/// Frees the muxer and encoders and removes the temporary unless finished.
	void discard();

	fs::path output_;
	fs::path temporary_;
	ClipFormat format_ = ClipFormat::Mp4H264;
	ClipSpec spec_;
	Codecs codecs_ {};
	const AVCodec *videoCodec_ = nullptr;
	AudioClip audio_;
	bool hasAudio_ = false;

	OutputPtr mux_;
	CodecPtr video_;
	CodecPtr sound_;
	AVStream *videoStream_ = nullptr;
	AVStream *soundStream_ = nullptr;
	FramePtr picture_;
	FramePtr samples_;
	PacketPtr packet_;
	cv::Mat staging_; ///< The frame as [0, 1] float, or 16-bit codes (FFV1).
	cv::Mat ycc_; ///< Y'CbCr' before quantisation.
	int soundChunk_ = 0; ///< Sample frames per audio frame.
	std::int64_t soundNext_ = 0; ///< First sample frame not yet encoded.

	int frames_ = 0;
	int type_ = -1;
	bool started_ = false;
	bool finished_ = false;
	bool failed_ = false;
};

core::Result<std::unique_ptr<ClipWriter>> VideoWriter::open(const fs::path &output,
                                                            ClipFormat format, const ClipSpec &spec,
                                                            const AudioClip *audio)
{
	// Failures come back as values with FFmpeg's message (as in the file
	// backend); its own log would only repeat them, and x264's and the
	// muxers' notes, on stderr.
	av_log_set_level(AV_LOG_FATAL);
	std::unique_ptr<VideoWriter> w(new VideoWriter());
	w->output_ = output;
	w->format_ = format;
	w->spec_ = spec;
	w->codecs_ = codecsOf(format);
	const std::string name = output.string();
	w->videoCodec_ = avcodec_find_encoder_by_name(w->codecs_.video);
	if (!w->videoCodec_)
		return makeError(ErrorCode::Unsupported,
		                 name + ": libavcodec has no " + w->codecs_.video + " encoder");
	if (format == ClipFormat::Mp4H264 && (spec.size.width % 2 || spec.size.height % 2))
		return makeError(
		        ErrorCode::InvalidArgument,
		        name + ": H.264 4:2:0 needs an even width and height, the clip is " +
		                std::to_string(spec.size.width) + "x" +
		                std::to_string(spec.size.height) +
		                " (crop or pad it, or write .mov or .mkv)");
	const AVCodec *audioCodec = nullptr;
	if (audio) {
		if (audio->sampleRate < 8000 || audio->sampleRate > 192000)
			return makeError(ErrorCode::InvalidArgument,
			                 name + ": audio sample rate " +
			                         std::to_string(audio->sampleRate) +
			                         " is outside 8000..192000");
		if (audio->channels < 1 || audio->channels > 8)
			return makeError(ErrorCode::InvalidArgument,
			                 name + ": audio has " + std::to_string(audio->channels) +
			                         " channels (1 to 8)");
		if (audio->samples.empty() ||
		    audio->samples.size() % static_cast<std::size_t>(audio->channels) != 0)
			return makeError(
			        ErrorCode::InvalidArgument,
			        name + ": audio holds " + std::to_string(audio->samples.size()) +
			                " samples, not a whole, non-zero number of " +
			                std::to_string(audio->channels) + "-channel frames");
		audioCodec = avcodec_find_encoder_by_name(w->codecs_.audio);
		if (!audioCodec)
			return makeError(ErrorCode::Unsupported, name + ": libavcodec has no " +
			                                                 w->codecs_.audio +
			                                                 " encoder");
		w->audio_ = *audio;
		w->hasAudio_ = true;
		if (spec.frames > 0)
			if (auto ok = w->checkAudioDuration(spec.frames); !ok)
				return std::unexpected(ok.error());
	}

	w->temporary_ = temporaryFor(output);
	AVFormatContext *raw = nullptr;
	if (const int e = avformat_alloc_output_context2(&raw, nullptr, w->codecs_.muxer,
	                                                 w->temporary_.c_str());
	    e < 0 || !raw)
		return makeError(ErrorCode::Unsupported, name + ": no " + w->codecs_.muxer +
		                                                 " muxer (" + errorText(e) + ")");
	w->mux_.reset(raw);
	// No random Matroska segment UID, no library version strings: the
	// same frames give the same bytes.
	w->mux_->flags |= AVFMT_FLAG_BITEXACT;
	if (const int e = avio_open(&w->mux_->pb, w->temporary_.c_str(), AVIO_FLAG_WRITE); e < 0)
		return makeError(ErrorCode::IoError,
		                 name + ": cannot create a file in folder " +
		                         (output.parent_path().empty()
		                                  ? std::string(".")
		                                  : output.parent_path().string()) +
		                         " (" + errorText(e) + ")");
	// From here on the temporary exists; any failure removes it (~VideoWriter).
	w->packet_.reset(av_packet_alloc());
	if (!w->packet_)
		return makeError(ErrorCode::IoError, name + ": out of memory");
	if (audioCodec)
		if (auto ok = w->openAudioEncoder(*audioCodec); !ok)
			return std::unexpected(ok.error());
	return std::unique_ptr<ClipWriter>(std::move(w));
}

core::Result<void> VideoWriter::checkAudioDuration(int frames) const
{
	const double video = static_cast<double>(frames) / spec_.fps.value();
	const double sound =
	        static_cast<double>(audio_.frameCount()) / static_cast<double>(audio_.sampleRate);
	if (std::abs(video - sound) <= 1.0 / spec_.fps.value() + 1e-9)
		return {};
	return makeError(ErrorCode::InvalidArgument,
	                 output_.string() + ": the audio lasts " + std::to_string(sound) +
	                         " s, the video " + std::to_string(frames) +
	                         " frames = " + std::to_string(video) +
	                         " s; they must match within one frame (cut the audio to the "
	                         "clip's span, or give silence)");
}

core::Result<void> VideoWriter::openAudioEncoder(const AVCodec &codec)
{
	const std::string name = output_.string();
	if (codec.supported_samplerates) {
		bool supported = false;
		std::string rates;
		for (const int *r = codec.supported_samplerates; *r; ++r) {
			supported = supported || *r == audio_.sampleRate;
			rates += (rates.empty() ? "" : ", ") + std::to_string(*r);
		}
		if (!supported)
			return makeError(ErrorCode::InvalidArgument,
			                 name + ": " + codec.name + " does not take " +
			                         std::to_string(audio_.sampleRate) + " Hz (" +
			                         rates + ")");
	}
	sound_.reset(avcodec_alloc_context3(&codec));
	samples_.reset(av_frame_alloc());
	if (!sound_ || !samples_)
		return makeError(ErrorCode::IoError, name + ": out of memory");
	AVCodecContext &c = *sound_;
	c.sample_rate = audio_.sampleRate;
	c.time_base = AVRational { 1, audio_.sampleRate };
	av_channel_layout_default(&c.ch_layout, audio_.channels);
	if (format_ == ClipFormat::Mp4H264) {
		c.sample_fmt = AV_SAMPLE_FMT_FLTP;
		c.bit_rate = kAacBitsPerChannel * audio_.channels;
	} else {
		// pcm_s24le and FLAC take 24-bit samples in the upper bits of int32.
		c.sample_fmt = AV_SAMPLE_FMT_S32;
		c.bits_per_raw_sample = 24;
	}
	c.flags |= AV_CODEC_FLAG_BITEXACT;
	if (mux_->oformat->flags & AVFMT_GLOBALHEADER)
		c.flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
	c.thread_count = 1;
	if (const int e = avcodec_open2(&c, &codec, nullptr); e < 0)
		return makeError(ErrorCode::InvalidArgument,
		                 name + ": the " + codec.name + " encoder does not take " +
		                         std::to_string(audio_.channels) + " channels at " +
		                         std::to_string(audio_.sampleRate) + " Hz (" +
		                         errorText(e) + ")");
	soundChunk_ = c.frame_size > 0 ? c.frame_size : kPcmChunk;
	AVFrame &f = *samples_;
	f.format = c.sample_fmt;
	f.sample_rate = c.sample_rate;
	f.nb_samples = soundChunk_;
	if (const int e = av_channel_layout_copy(&f.ch_layout, &c.ch_layout); e < 0)
		return makeError(ErrorCode::IoError,
		                 name + ": out of memory (" + errorText(e) + ")");
	if (const int e = av_frame_get_buffer(&f, 0); e < 0)
		return makeError(ErrorCode::IoError,
		                 name + ": out of memory (" + errorText(e) + ")");
	return {};
}

core::Result<void> VideoWriter::start(int type)
{
	const std::string name = output_.string();
	video_.reset(avcodec_alloc_context3(videoCodec_));
	picture_.reset(av_frame_alloc());
	if (!video_ || !picture_)
		return fail(ErrorCode::IoError, "out of memory");
	AVCodecContext &c = *video_;
	c.width = spec_.size.width;
	c.height = spec_.size.height;
	// Frame n has pts n: exact for any rational rate.
	c.time_base = AVRational { spec_.fps.den, spec_.fps.num };
	c.framerate = AVRational { spec_.fps.num, spec_.fps.den };
	c.sample_aspect_ratio = AVRational { 1, 1 };
	c.thread_count = spec_.threads;
	c.flags |= AV_CODEC_FLAG_BITEXACT;
	if (mux_->oformat->flags & AVFMT_GLOBALHEADER)
		c.flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
	c.color_primaries = AVCOL_PRI_BT709;
	c.color_trc = AVCOL_TRC_BT709;
	c.colorspace = AVCOL_SPC_BT709;
	c.color_range = AVCOL_RANGE_MPEG;
	c.chroma_sample_location = AVCHROMA_LOC_LEFT;
	auto option = [&](const char *key, const std::string &value) -> core::Result<void> {
		if (const int e = av_opt_set(c.priv_data, key, value.c_str(), 0); e < 0)
			return fail(ErrorCode::InvalidArgument,
			            std::string(codecs_.video) + " option " + key + "=" + value +
			                    " refused (" + errorText(e) + ")");
		return {};
	};
	core::Result<void> ok;
	switch (format_) {
	case ClipFormat::Mp4H264:
		c.pix_fmt = AV_PIX_FMT_YUV420P;
		if (ok = option("preset", spec_.preset); ok)
			ok = option("crf", std::to_string(spec_.crf));
		break;
	case ClipFormat::MovProRes:
		c.pix_fmt = AV_PIX_FMT_YUV422P10LE;
		ok = option("profile", "hq");
		break;
	default:
		// 8-bit frames as FFV1's RGB mode (bgr0 in memory), float frames as
		// 16-bit planes; both lossless.
		c.pix_fmt = type == CV_8UC3 ? AV_PIX_FMT_BGR0 : AV_PIX_FMT_GBRP16LE;
		c.colorspace = AVCOL_SPC_RGB;
		c.color_range = AVCOL_RANGE_JPEG;
		// Version 3: slices with CRCs; every frame a key frame, so each
		// decodes alone; the range coder, which 16-bit samples need.
		c.level = 3;
		c.slices = kFfv1Slices;
		c.gop_size = 1;
		ok = option("coder", "range_def");
		break;
	}
	if (!ok)
		return ok;
	if (const int e = avcodec_open2(&c, videoCodec_, nullptr); e < 0)
		return fail(ErrorCode::InvalidArgument,
		            std::string("the ") + codecs_.video + " encoder does not open for " +
		                    std::to_string(c.width) + "x" + std::to_string(c.height) +
		                    " at " + std::to_string(spec_.fps.num) + "/" +
		                    std::to_string(spec_.fps.den) + " fps (" + errorText(e) + ")");

	videoStream_ = avformat_new_stream(mux_.get(), nullptr);
	if (!videoStream_)
		return fail(ErrorCode::IoError, "out of memory");
	if (const int e = avcodec_parameters_from_context(videoStream_->codecpar, &c); e < 0)
		return fail(ErrorCode::IoError, "stream parameters (" + errorText(e) + ")");
	videoStream_->time_base = c.time_base;
	videoStream_->avg_frame_rate = c.framerate;
	videoStream_->r_frame_rate = c.framerate;
	if (hasAudio_) {
		soundStream_ = avformat_new_stream(mux_.get(), nullptr);
		if (!soundStream_)
			return fail(ErrorCode::IoError, "out of memory");
		if (const int e =
		            avcodec_parameters_from_context(soundStream_->codecpar, sound_.get());
		    e < 0)
			return fail(ErrorCode::IoError, "stream parameters (" + errorText(e) + ")");
		soundStream_->time_base = sound_->time_base;
	}
	for (const auto &[key, value] : spec_.metadata)
		if (const int e = av_dict_set(&mux_->metadata, key.c_str(), value.c_str(), 0);
		    e < 0)
			return fail(ErrorCode::IoError, "metadata (" + errorText(e) + ")");
	// MP4 and MOV keep arbitrary keys only as `mdta` metadata; MP4 puts its
	// index first for streaming.
	const char *movflags = format_ == ClipFormat::Mp4H264     ? "+faststart+use_metadata_tags"
	                       : format_ == ClipFormat::MovProRes ? "+use_metadata_tags"
	                                                          : nullptr;
	AVDictionary *options = nullptr;
	if (movflags)
		if (const int e = av_dict_set(&options, "movflags", movflags, 0); e < 0)
			return fail(ErrorCode::IoError, "muxer options (" + errorText(e) + ")");
	const int e = avformat_write_header(mux_.get(), &options);
	const AVDictionaryEntry *ignored = av_dict_get(options, "", nullptr, AV_DICT_IGNORE_SUFFIX);
	const std::string ignoredKey = ignored ? ignored->key : "";
	av_dict_free(&options);
	if (e < 0)
		return fail(ErrorCode::IoError, "cannot write the header (" + errorText(e) + ")");
	if (!ignoredKey.empty())
		return fail(ErrorCode::Unsupported, std::string("the ") + codecs_.muxer +
		                                            " muxer ignored option " + ignoredKey);

	AVFrame &f = *picture_;
	f.format = c.pix_fmt;
	f.width = c.width;
	f.height = c.height;
	// ProRes writes the frame's colour tags into each frame header (x264
	// takes the context's): both say the same.
	f.color_primaries = c.color_primaries;
	f.color_trc = c.color_trc;
	f.colorspace = c.colorspace;
	f.color_range = c.color_range;
	f.chroma_location = c.chroma_sample_location;
	f.sample_aspect_ratio = c.sample_aspect_ratio;
	if (const int err = av_frame_get_buffer(&f, 0); err < 0)
		return fail(ErrorCode::IoError, "out of memory (" + errorText(err) + ")");
	type_ = type;
	started_ = true;
	return {};
}

void VideoWriter::fillPicture(const cv::Mat &frame)
{
	AVFrame &f = *picture_;
	const int w = spec_.size.width, h = spec_.size.height;
	if (format_ == ClipFormat::Mp4H264 || format_ == ClipFormat::MovProRes) {
		if (frame.type() == CV_8UC3) {
			frame.convertTo(staging_, CV_32FC3, 1.0 / 255.0);
		} else {
			frame.copyTo(staging_);
			cv::patchNaNs(staging_, 0.0);
			staging_ = cv::max(cv::min(staging_, 1.0), 0.0);
		}
		if (format_ == ClipFormat::Mp4H264)
			writeYcbcr<std::uint8_t>(staging_, 8, true, ycc_, f);
		else
			writeYcbcr<std::uint16_t>(staging_, 10, false, ycc_, f);
		return;
	}
	if (frame.type() == CV_8UC3) {
		for (int y = 0; y < h; ++y) {
			const std::uint8_t *src = frame.ptr<std::uint8_t>(y);
			std::uint8_t *dst =
			        f.data[0] + static_cast<std::ptrdiff_t>(y) * f.linesize[0];
			for (int x = 0; x < w; ++x) {
				dst[4 * x] = src[3 * x];
				dst[4 * x + 1] = src[3 * x + 1];
				dst[4 * x + 2] = src[3 * x + 2];
				dst[4 * x + 3] = 0;
			}
		}
		return;
	}
	frame.convertTo(staging_, CV_16UC3, 65535.0);
	for (int y = 0; y < h; ++y) {
		const auto *src = staging_.ptr<std::uint16_t>(y);
		// GBRP planes: data[0] green, data[1] blue, data[2] red.
		auto *g = reinterpret_cast<std::uint16_t *>(
		        f.data[0] + static_cast<std::ptrdiff_t>(y) * f.linesize[0]);
		auto *b = reinterpret_cast<std::uint16_t *>(
		        f.data[1] + static_cast<std::ptrdiff_t>(y) * f.linesize[1]);
		auto *r = reinterpret_cast<std::uint16_t *>(
		        f.data[2] + static_cast<std::ptrdiff_t>(y) * f.linesize[2]);
		for (int x = 0; x < w; ++x) {
			b[x] = src[3 * x];
			g[x] = src[3 * x + 1];
			r[x] = src[3 * x + 2];
		}
	}
}

core::Result<void> VideoWriter::encode(AVCodecContext &encoder, AVStream &stream,
                                       const AVFrame *frame, const char *what)
{
	if (const int e = avcodec_send_frame(&encoder, frame); e < 0)
		return fail(ErrorCode::IoError, std::string("the ") + encoder.codec->name +
		                                        " encoder refused " + what + " (" +
		                                        errorText(e) + ")");
	for (;;) {
		const int e = avcodec_receive_packet(&encoder, packet_.get());
		if (e == AVERROR(EAGAIN) || e == AVERROR_EOF)
			return {};
		if (e < 0)
			return fail(ErrorCode::IoError, std::string("the ") + encoder.codec->name +
			                                        " encoder failed (" + errorText(e) +
			                                        ")");
		// Constant frame rate: each video packet lasts one frame.
		if (&encoder == video_.get() && packet_->duration == 0)
			packet_->duration = 1;
		av_packet_rescale_ts(packet_.get(), encoder.time_base, stream.time_base);
		packet_->stream_index = stream.index;
		if (const int w = av_interleaved_write_frame(mux_.get(), packet_.get()); w < 0)
			return fail(ErrorCode::IoError, "cannot write (" + errorText(w) + ")");
	}
}

core::Result<void> VideoWriter::encodeAudio(std::int64_t until)
{
	const auto total = static_cast<std::int64_t>(audio_.frameCount());
	until = std::min(until, total);
	const int channels = audio_.channels;
	while (soundNext_ < until) {
		// Whole frames only, but the last (AAC and FLAC take a short last frame).
		const int n =
		        static_cast<int>(std::min<std::int64_t>(soundChunk_, total - soundNext_));
		AVFrame &f = *samples_;
		if (const int e = av_frame_make_writable(&f); e < 0)
			return fail(ErrorCode::IoError, "out of memory (" + errorText(e) + ")");
		f.nb_samples = n;
		const float *src = audio_.samples.data() + soundNext_ * channels;
		if (f.format == AV_SAMPLE_FMT_FLTP) {
			for (int ch = 0; ch < channels; ++ch) {
				auto *dst = reinterpret_cast<float *>(f.extended_data[ch]);
				for (int i = 0; i < n; ++i) {
					const float x = src[i * channels + ch];
					dst[i] = std::isnan(x) ? 0.0f : std::clamp(x, -1.0f, 1.0f);
				}
			}
		} else {
			auto *dst = reinterpret_cast<std::int32_t *>(f.data[0]);
			for (int i = 0; i < n * channels; ++i)
				dst[i] = toS24(src[i]);
		}
		f.pts = soundNext_;
		if (auto ok = encode(*sound_, *soundStream_, &f, "audio"); !ok)
			return ok;
		soundNext_ += n;
	}
	return {};
}

core::Result<void> VideoWriter::write(const cv::Mat &frame)
{
	if (failed_ || finished_)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": the writer has " +
		                         (failed_ ? "failed" : "finished") + "; no more frames");
	if (auto ok = checkFrame(output_, spec_, frame, type_, frames_); !ok)
		return ok;
	if (spec_.frames > 0 && frames_ >= spec_.frames)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": frame " + std::to_string(frames_) +
		                         " is beyond the " + std::to_string(spec_.frames) +
		                         " frames the clip was opened for");
	if (!started_)
		if (auto ok = start(frame.type()); !ok)
			return ok;
	if (const int e = av_frame_make_writable(picture_.get()); e < 0)
		return fail(ErrorCode::IoError, "out of memory (" + errorText(e) + ")");
	fillPicture(frame);
	picture_->pts = frames_;
	if (auto ok = encode(*video_, *videoStream_, picture_.get(), "a frame"); !ok)
		return ok;
	++frames_;
	if (hasAudio_) {
		// The sound up to the end of this frame, so the muxer interleaves
		// as it goes.
		const std::int64_t until = av_rescale(
		        frames_, static_cast<std::int64_t>(audio_.sampleRate) * spec_.fps.den,
		        spec_.fps.num);
		if (auto ok = encodeAudio(until); !ok)
			return ok;
	}
	return {};
}

core::Result<void> VideoWriter::finish()
{
	if (failed_ || finished_)
		return makeError(ErrorCode::InvalidArgument,
		                 output_.string() + ": the writer has " +
		                         (failed_ ? "failed" : "finished") + " already");
	if (frames_ == 0)
		return fail(ErrorCode::InvalidArgument, "no frame was written");
	if (spec_.frames > 0 && frames_ != spec_.frames)
		return fail(ErrorCode::InvalidArgument,
		            std::to_string(frames_) + " frames written, the clip was opened for " +
		                    std::to_string(spec_.frames));
	if (hasAudio_ && spec_.frames == 0)
		if (auto ok = checkAudioDuration(frames_); !ok)
			return abandon(ok.error());
	if (auto ok = encode(*video_, *videoStream_, nullptr, "the end of the stream"); !ok)
		return ok;
	if (hasAudio_) {
		if (auto ok = encodeAudio(static_cast<std::int64_t>(audio_.frameCount())); !ok)
			return ok;
		if (auto ok = encode(*sound_, *soundStream_, nullptr, "the end of the audio"); !ok)
			return ok;
	}
	if (const int e = av_write_trailer(mux_.get()); e < 0)
		return fail(ErrorCode::IoError, "cannot finish the file (" + errorText(e) + ")");
	if (const int e = avio_closep(&mux_->pb); e < 0)
		return fail(ErrorCode::IoError, "cannot close the file (" + errorText(e) + ")");
	if (auto ok = syncFile(temporary_, output_); !ok)
		return abandon(ok.error());
	if (auto ok = placeWithSidecar(
	            output_, spec_,
	            [&] { return moveIntoPlace(temporary_, output_, spec_.overwrite); });
	    !ok)
		return abandon(ok.error());
	finished_ = true;
	discard();
	return {};
}

core::Result<void> VideoWriter::fail(ErrorCode code, const std::string &message)
{
	return abandon(core::Error { code, output_.string() + ": " + message });
}

core::Result<void> VideoWriter::abandon(core::Error error)
{
	discard();
	failed_ = true;
	return std::unexpected(std::move(error));
}

void VideoWriter::discard()
{
	video_.reset();
	sound_.reset();
	mux_.reset(); // closes the file before it is removed
	if (!finished_ && !temporary_.empty())
		removeQuietly(temporary_);
}

} // namespace

bool videoFormatAvailable(ClipFormat format)
{
	const Codecs codecs = codecsOf(format);
	return avcodec_find_encoder_by_name(codecs.video) &&
	       avcodec_find_encoder_by_name(codecs.audio) &&
	       av_guess_format(codecs.muxer, nullptr, nullptr);
}

core::Result<std::unique_ptr<ClipWriter>> openVideoWriter(const fs::path &output, ClipFormat format,
                                                          const ClipSpec &spec,
                                                          const AudioClip *audio)
{
	return VideoWriter::open(output, format, spec, audio);
}

#else

bool videoFormatAvailable(ClipFormat)
{
	return false;
}

core::Result<std::unique_ptr<ClipWriter>> openVideoWriter(const fs::path &output, ClipFormat,
                                                          const ClipSpec &, const AudioClip *)
{
	return makeError(ErrorCode::Unsupported,
	                 output.string() + ": writing video needs FFmpeg, which this build "
	                                   "does not have (write an image sequence)");
}

#endif

} // namespace timeslice::effects::internal
