// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The "file" backend: recorded footage as a camera. device is either a
// video file, decoded through FFmpeg's libraries (frames carry their
// presentation timestamps; the audio stream is kept for time alignment), or
// a folder of images with a timestamps.csv ("file,timestamp_ns" per line).
//
// Options: paced (true | false, default true: deliver frames at their
// timestamps like a live camera; false: as fast as they decode).
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <mutex>
#include <sstream>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/imgutils.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

#include "convert.h"
#include "frame_pool.h"
#include "timeslice/capture/source.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/internal/libav.h"

namespace timeslice::capture {

namespace {

namespace fs = std::filesystem;

using core::internal::av::CodecPtr;
using core::internal::av::errorText;
using core::internal::av::InputPtr;
using core::internal::av::PacketPtr;
using core::internal::av::SwrPtr;
using core::internal::av::SwsPtr;
/// FFmpeg's frame (FramePtr is the capture pool's).
using AvFramePtr = core::internal::av::FramePtr;

Capabilities fileCapabilities(bool audio, bool paced)
{
	Capabilities caps;
	caps.formats = { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 };
	caps.deviceTimestamps = true;
	caps.audio = audio;
	// Paced, a file stands in for a camera and is recorded like one;
	// unpaced, it is read as fast as the recorder takes it.
	caps.live = paced;
	return caps;
}

/// An opened stream of one type (video or audio) of a media file.
struct Decoder {
	InputPtr format;
	CodecPtr codec;
	int stream = -1;
	AVRational timeBase { 1, 1 };
	std::int64_t startPts = 0;
};

Result<Decoder> openDecoder(const std::string &path, AVMediaType type, const std::string &who)
{
	Decoder d;
	AVFormatContext *raw = nullptr;
	if (const int e = avformat_open_input(&raw, path.c_str(), nullptr, nullptr); e < 0)
		return core::makeError(ErrorCode::NotFound,
		                       who + path + ": cannot open (" + errorText(e) + ")");
	d.format.reset(raw);
	if (const int e = avformat_find_stream_info(d.format.get(), nullptr); e < 0)
		return core::makeError(ErrorCode::InvalidArgument,
		                       who + path + ": cannot read stream info (" + errorText(e) +
		                               ")");
	const AVCodec *codec = nullptr;
	d.stream = av_find_best_stream(d.format.get(), type, -1, -1, &codec, 0);
	if (d.stream < 0)
		return core::makeError(ErrorCode::InvalidArgument,
		                       who + path + ": no " +
		                               (type == AVMEDIA_TYPE_VIDEO ? "video" : "audio") +
		                               " stream (" + errorText(d.stream) + ")");
	AVStream *st = d.format->streams[d.stream];
	d.codec.reset(avcodec_alloc_context3(codec));
	if (!d.codec || avcodec_parameters_to_context(d.codec.get(), st->codecpar) < 0)
		return core::makeError(ErrorCode::IoError,
		                       who + path + ": cannot set up the decoder");
	d.codec->thread_count = 1; // frames are decoded on the camera's own thread
	if (const int e = avcodec_open2(d.codec.get(), codec, nullptr); e < 0)
		return core::makeError(ErrorCode::InvalidArgument,
		                       who + path + ": cannot open the " + codec->name +
		                               " decoder (" + errorText(e) + ")");
	d.timeBase = st->time_base;
	d.startPts = st->start_time == AV_NOPTS_VALUE ? 0 : st->start_time;
	return d;
}

std::int64_t ptsToNs(std::int64_t pts, AVRational tb)
{
	return av_rescale_q(pts, tb, AVRational { 1, 1'000'000'000 });
}

/// Paces delivery at the frames' own timestamps, interruptibly.
class Pacer
{
public:
	void start()
	{
		const std::lock_guard lock(mutex_);
		stopped_ = false;
		epoch_ = std::chrono::steady_clock::now();
	}
	/// Waits until \p ns after start(); false when stopped.
	bool waitUntil(std::int64_t ns)
	{
		std::unique_lock lock(mutex_);
		return !wake_.wait_until(lock, epoch_ + std::chrono::nanoseconds(ns),
		                         [&] { return stopped_; });
	}
	void stop()
	{
		{
			const std::lock_guard lock(mutex_);
			stopped_ = true;
		}
		wake_.notify_all();
	}
	bool stopped()
	{
		const std::lock_guard lock(mutex_);
		return stopped_;
	}

private:
	std::mutex mutex_;
	std::condition_variable wake_;
	bool stopped_ = true;
	std::chrono::steady_clock::time_point epoch_;
};

class VideoFileSource final : public Source
{
public:
	VideoFileSource(CameraConfig config, Decoder decoder, bool paced)
	    : config_(std::move(config)), decoder_(std::move(decoder)), paced_(paced),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height))),
	      packet_(av_packet_alloc()), decoded_(av_frame_alloc())
	{}
	~VideoFileSource() override { stop(); }

	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override { return fileCapabilities(hasAudio(), paced_); }
	Result<void> start() override
	{
		pacer_.start();
		return {};
	}
	void stop() override { pacer_.stop(); }

	Result<FramePtr> next() override
	{
		if (pacer_.stopped())
			return core::makeError(ErrorCode::Cancelled,
			                       "camera '" + config_.id + "' is not streaming");
		for (;;) {
			const int got = avcodec_receive_frame(decoder_.codec.get(), decoded_.get());
			if (got == 0)
				return deliver();
			if (got == AVERROR_EOF)
				return FramePtr {}; // end of the file
			if (got != AVERROR(EAGAIN))
				return core::makeError(ErrorCode::IoError,
				                       who() + "decoding failed (" +
				                               errorText(got) + ")");
			if (flushed_) // drained, no more frames
				return FramePtr {};
			const int r = av_read_frame(decoder_.format.get(), packet_.get());
			if (r == AVERROR_EOF) {
				avcodec_send_packet(decoder_.codec.get(), nullptr);
				flushed_ = true;
				continue;
			}
			if (r < 0)
				return core::makeError(ErrorCode::IoError,
				                       who() + "reading failed (" + errorText(r) +
				                               ")");
			if (packet_->stream_index == decoder_.stream) {
				const int s =
				        avcodec_send_packet(decoder_.codec.get(), packet_.get());
				if (s < 0 && s != AVERROR(EAGAIN)) {
					av_packet_unref(packet_.get());
					return core::makeError(ErrorCode::IoError,
					                       who() + "decoding failed (" +
					                               errorText(s) + ")");
				}
			}
			av_packet_unref(packet_.get());
		}
	}

	Result<AudioTrack> audio() override
	{
		auto d = openDecoder(config_.device, AVMEDIA_TYPE_AUDIO, who());
		if (!d)
			return core::makeError(ErrorCode::Unsupported, d.error().message);
		AudioTrack track;
		track.sampleRate = d->codec->sample_rate;
		track.channels = d->codec->ch_layout.nb_channels;
		// On the frames' clock: both are relative to the video's start.
		track.startNs = ptsToNs(d->startPts, d->timeBase) -
		                ptsToNs(decoder_.startPts, decoder_.timeBase);
		SwrContext *raw = nullptr;
		if (swr_alloc_set_opts2(&raw, &d->codec->ch_layout, AV_SAMPLE_FMT_FLT,
		                        d->codec->sample_rate, &d->codec->ch_layout,
		                        d->codec->sample_fmt, d->codec->sample_rate, 0,
		                        nullptr) < 0 ||
		    swr_init(raw) < 0) {
			swr_free(&raw);
			return core::makeError(ErrorCode::IoError,
			                       who() + "cannot convert its audio");
		}
		SwrPtr swr(raw);
		PacketPtr packet(av_packet_alloc());
		AvFramePtr frame(av_frame_alloc());
		auto drain = [&]() -> Result<void> {
			for (;;) {
				const int got = avcodec_receive_frame(d->codec.get(), frame.get());
				if (got == AVERROR(EAGAIN) || got == AVERROR_EOF)
					return {};
				if (got < 0)
					return core::makeError(ErrorCode::IoError,
					                       who() + "audio decoding failed (" +
					                               errorText(got) + ")");
				const std::size_t at = track.samples.size();
				track.samples.resize(
				        at + static_cast<std::size_t>(frame->nb_samples) *
				                     static_cast<std::size_t>(track.channels));
				auto *out =
				        reinterpret_cast<std::uint8_t *>(track.samples.data() + at);
				const int n = swr_convert(
				        swr.get(), &out, frame->nb_samples,
				        const_cast<const std::uint8_t **>(frame->extended_data),
				        frame->nb_samples);
				track.samples.resize(
				        at + static_cast<std::size_t>(std::max(n, 0)) *
				                     static_cast<std::size_t>(track.channels));
			}
		};
		while (av_read_frame(d->format.get(), packet.get()) >= 0) {
			if (packet->stream_index == d->stream)
				avcodec_send_packet(d->codec.get(), packet.get());
			av_packet_unref(packet.get());
			if (auto ok = drain(); !ok)
				return std::unexpected(ok.error());
		}
		avcodec_send_packet(d->codec.get(), nullptr);
		if (auto ok = drain(); !ok)
			return std::unexpected(ok.error());
		return track;
	}

private:
	std::string who() const { return "camera '" + config_.id + "': " + config_.device + ": "; }

	bool hasAudio() const
	{
		for (unsigned i = 0; i < decoder_.format->nb_streams; ++i)
			if (decoder_.format->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_AUDIO)
				return true;
		return false;
	}

	Result<FramePtr> deliver()
	{
		const AVFrame &f = *decoded_;
		const std::int64_t pts =
		        f.best_effort_timestamp == AV_NOPTS_VALUE ? f.pts : f.best_effort_timestamp;
		const std::int64_t ns = ptsToNs(pts - decoder_.startPts, decoder_.timeBase);
		const bool grey = config_.format == PixelFormat::Mono8;
		sws_.reset(sws_getCachedContext(
		        sws_.release(), f.width, f.height, static_cast<AVPixelFormat>(f.format),
		        config_.width, config_.height, grey ? AV_PIX_FMT_GRAY8 : AV_PIX_FMT_BGR24,
		        SWS_BILINEAR, nullptr, nullptr, nullptr));
		if (!sws_)
			return core::makeError(ErrorCode::Unsupported,
			                       who() + "cannot convert its pixel format " +
			                               std::to_string(f.format));
		auto frame = pool_->acquire();
		const bool direct = config_.format != PixelFormat::BayerRggb8;
		if (!direct)
			bgr_.create(config_.height, config_.width, CV_8UC3);
		std::uint8_t *dst[4] = { direct ? frame->data.data() : bgr_.data, nullptr, nullptr,
			                 nullptr };
		int dstStride[4] = { direct ? config_.width * (grey ? 1 : 3)
			                    : static_cast<int>(bgr_.step[0]),
			             0, 0, 0 };
		sws_scale(sws_.get(), f.data, f.linesize, 0, f.height, dst, dstStride);
		if (!direct)
			internal::convertFromBgr(bgr_, config_.format, frame->data.data());
		av_frame_unref(decoded_.get());
		if (paced_ && !pacer_.waitUntil(ns))
			return core::makeError(ErrorCode::Cancelled,
			                       "camera '" + config_.id + "' stopped");
		frame->format = config_.format;
		frame->width = config_.width;
		frame->height = config_.height;
		frame->sequence = sequence_++;
		frame->deviceNs = ns;
		frame->hostNs = hostNowNs();
		return FramePtr(std::move(frame));
	}

	CameraConfig config_;
	Decoder decoder_;
	bool paced_;
	std::shared_ptr<FramePool> pool_;
	PacketPtr packet_;
	AvFramePtr decoded_;
	SwsPtr sws_;
	cv::Mat bgr_;
	bool flushed_ = false;
	std::uint64_t sequence_ = 0;
	Pacer pacer_;
};

/// A folder of images with timestamps.csv.
class ImageFolderSource final : public Source
{
public:
	ImageFolderSource(CameraConfig config,
	                  std::vector<std::pair<fs::path, std::int64_t>> frames, bool paced)
	    : config_(std::move(config)), frames_(std::move(frames)), paced_(paced),
	      pool_(std::make_shared<FramePool>(
	              core::frameBytes(config_.format, config_.width, config_.height)))
	{}
	~ImageFolderSource() override { stop(); }
	const CameraConfig &config() const override { return config_; }
	Capabilities capabilities() const override { return fileCapabilities(false, paced_); }
	Result<void> start() override
	{
		pacer_.start();
		return {};
	}
	void stop() override { pacer_.stop(); }
	Result<FramePtr> next() override
	{
		if (pacer_.stopped())
			return core::makeError(ErrorCode::Cancelled,
			                       "camera '" + config_.id + "' is not streaming");
		if (index_ >= frames_.size())
			return FramePtr {};
		const auto &[path, ns] = frames_[index_];
		auto image = core::readImage(path);
		if (!image)
			return core::makeError(ErrorCode::IoError, "camera '" + config_.id + "': " +
			                                                   image.error().message);
		cv::Mat bgr = *image;
		if (bgr.cols != config_.width || bgr.rows != config_.height)
			cv::resize(bgr, bgr, cv::Size(config_.width, config_.height), 0, 0,
			           cv::INTER_AREA);
		auto frame = pool_->acquire();
		internal::convertFromBgr(bgr, config_.format, frame->data.data());
		if (paced_ && !pacer_.waitUntil(ns - frames_.front().second))
			return core::makeError(ErrorCode::Cancelled,
			                       "camera '" + config_.id + "' stopped");
		frame->format = config_.format;
		frame->width = config_.width;
		frame->height = config_.height;
		frame->sequence = index_++;
		frame->deviceNs = ns;
		frame->hostNs = hostNowNs();
		return FramePtr(std::move(frame));
	}

private:
	CameraConfig config_;
	std::vector<std::pair<fs::path, std::int64_t>> frames_;
	bool paced_;
	std::shared_ptr<FramePool> pool_;
	std::size_t index_ = 0;
	Pacer pacer_;
};

Result<std::vector<std::pair<fs::path, std::int64_t>>> readTimestamps(const fs::path &folder,
                                                                      const std::string &who)
{
	const fs::path csv = folder / "timestamps.csv";
	std::ifstream in(csv);
	if (!in)
		return core::makeError(
		        ErrorCode::NotFound,
		        who + csv.string() +
		                ": missing (an image folder needs timestamps.csv with "
		                "\"file,timestamp_ns\" lines)");
	std::vector<std::pair<fs::path, std::int64_t>> frames;
	std::string line;
	int number = 0;
	while (std::getline(in, line)) {
		++number;
		if (line.empty() || line[0] == '#' || line.starts_with("file,"))
			continue;
		const auto comma = line.find(',');
		std::int64_t ns = 0;
		std::istringstream value(comma == std::string::npos ? "" : line.substr(comma + 1));
		if (comma == std::string::npos || !(value >> ns))
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + csv.string() + ":" + std::to_string(number) +
			                               ": expected \"file,timestamp_ns\"");
		const fs::path file = folder / line.substr(0, comma);
		if (!fs::exists(file))
			return core::makeError(ErrorCode::NotFound,
			                       who + csv.string() + ":" + std::to_string(number) +
			                               ": " + file.string() + " does not exist");
		if (!frames.empty() && ns <= frames.back().second)
			return core::makeError(ErrorCode::InvalidArgument,
			                       who + csv.string() + ":" + std::to_string(number) +
			                               ": timestamps must increase");
		frames.emplace_back(file, ns);
	}
	if (frames.empty())
		return core::makeError(ErrorCode::InvalidArgument,
		                       who + csv.string() + ": no frames");
	return frames;
}

class FileBackend final : public Backend
{
public:
	std::string_view name() const override { return "file"; }
	Result<std::vector<DeviceInfo>> enumerate() override
	{
		// Files are named in rig files; there is nothing to discover.
		return std::vector<DeviceInfo> {};
	}
	bool supports(std::string_view feature) const override
	{
		return feature == "device-timestamps" || feature == "audio";
	}
	Result<std::unique_ptr<Source>> open(const CameraConfig &config) override
	{
		// Failures come back as values with FFmpeg's message; its own log
		// would only repeat them on stderr.
		av_log_set_level(AV_LOG_FATAL);
		const std::string who =
		        config.locate("device").prefix() + "camera '" + config.id + "': ";
		for (const auto &[key, value] : config.options)
			if (key != "paced")
				return core::makeError(ErrorCode::InvalidArgument,
				                       config.locate("options." + key).prefix() +
				                               "camera '" + config.id +
				                               "': unknown file option '" + key +
				                               "' (known: paced)");
		bool paced = true;
		if (auto it = config.options.find("paced"); it != config.options.end()) {
			if (it->second != "true" && it->second != "false")
				return core::makeError(ErrorCode::InvalidArgument,
				                       who + "paced must be true or false");
			paced = it->second == "true";
		}
		std::error_code ec;
		if (config.device.empty() || !fs::exists(config.device, ec))
			return core::makeError(ErrorCode::NotFound,
			                       who + "file '" + config.device + "' does not exist");
		if (fs::is_directory(config.device, ec)) {
			auto frames = readTimestamps(config.device, who);
			if (!frames)
				return std::unexpected(frames.error());
			return std::unique_ptr<Source>(std::make_unique<ImageFolderSource>(
			        config, std::move(*frames), paced));
		}
		auto decoder = openDecoder(config.device, AVMEDIA_TYPE_VIDEO, who);
		if (!decoder)
			return std::unexpected(decoder.error());
		return std::unique_ptr<Source>(
		        std::make_unique<VideoFileSource>(config, std::move(*decoder), paced));
	}
};

} // namespace

} // namespace timeslice::capture

TS_REGISTER_BACKEND(timeslice::capture::FileBackend, file)
