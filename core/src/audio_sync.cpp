// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/audio_sync.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <numbers>
#include <sstream>

#include <opencv2/core.hpp>

#ifdef TS_HAVE_FFMPEG
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/error.h>
#include <libswresample/swresample.h>
}

#include "timeslice/core/internal/libav.h"
#endif

namespace timeslice::core {

namespace {

namespace fs = std::filesystem;

std::string noUsableAudio(const fs::path &file, const std::string &why)
{
	return file.string() + ": no usable audio (" + why + ")";
}

std::string formatNumber(double value, int precision)
{
	std::ostringstream s;
	s.precision(precision);
	s << value;
	return s.str();
}

#ifdef TS_HAVE_FFMPEG

std::string formatDecibels(double rms)
{
	char text[32];
	std::snprintf(text, sizeof(text), "%.1f", 20.0 * std::log10(rms));
	return text;
}

using internal::av::CodecPtr;
using internal::av::errorText;
using internal::av::FramePtr;
using internal::av::InputPtr;
using internal::av::PacketPtr;
using internal::av::SwrPtr;

/// The decoder's state while one file's sound is read: the open file and
/// codec, the resampler to mono float, and what has come out so far.
class AudioDecoder
{
public:
	AudioDecoder(const fs::path &file, int sampleRate) : file_(file), rate_(sampleRate) {}

	Result<AudioTrack> run()
	{
		if (auto ok = open(); !ok)
			return std::unexpected(ok.error());
		PacketPtr packet(av_packet_alloc());
		frame_.reset(av_frame_alloc());
		if (!packet || !frame_)
			return makeError(ErrorCode::IoError, file_.string() + ": out of memory");
		// Any read error ends the stream: a file cut short (a camera whose
		// battery died) still has good sound up to the break.
		while (av_read_frame(format_.get(), packet.get()) >= 0) {
			Result<void> ok;
			if (packet->stream_index == stream_)
				ok = send(packet.get());
			av_packet_unref(packet.get());
			if (!ok)
				return std::unexpected(ok.error());
		}
		if (auto ok = send(nullptr); !ok)
			return std::unexpected(ok.error());
		if (auto ok = flushResampler(); !ok)
			return std::unexpected(ok.error());
		return finish();
	}

private:
	Result<void> open()
	{
		// Failures come back as values with FFmpeg's message (as in the
		// file backend); its own log would only repeat them on stderr.
		av_log_set_level(AV_LOG_FATAL);
		AVFormatContext *raw = nullptr;
		if (const int e = avformat_open_input(&raw, file_.c_str(), nullptr, nullptr); e < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": not a media file FFmpeg reads (" +
			                         errorText(e) + ")");
		format_.reset(raw);
		if (const int e = avformat_find_stream_info(format_.get(), nullptr); e < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot read its streams (" +
			                         errorText(e) + ")");
		const AVCodec *codec = nullptr;
		stream_ = av_find_best_stream(format_.get(), AVMEDIA_TYPE_AUDIO, -1, -1, &codec, 0);
		if (stream_ == AVERROR_STREAM_NOT_FOUND)
			return makeError(ErrorCode::InvalidData,
			                 noUsableAudio(file_, "the file has no audio stream"));
		if (stream_ < 0 || !codec)
			return makeError(ErrorCode::InvalidData,
			                 noUsableAudio(file_, "no decoder for its audio stream (" +
			                                              errorText(stream_) + ")"));
		const AVStream *st = format_->streams[stream_];
		timeBase_ = st->time_base;
		zeroS_ = clockZeroS(*st);
		audioStartS_ = st->start_time == AV_NOPTS_VALUE
		                       ? zeroS_
		                       : static_cast<double>(st->start_time) * av_q2d(timeBase_);
		// The demuxer need not hand over the picture's packets.
		for (unsigned i = 0; i < format_->nb_streams; ++i)
			if (static_cast<int>(i) != stream_)
				format_->streams[i]->discard = AVDISCARD_ALL;

		codec_.reset(avcodec_alloc_context3(codec));
		if (!codec_ || avcodec_parameters_to_context(codec_.get(), st->codecpar) < 0)
			return makeError(ErrorCode::IoError,
			                 file_.string() + ": cannot set up the audio decoder");
		// The packet time base lets the decoder move a frame's timestamp
		// past the start padding it drops (AAC priming, Opus pre-skip).
		codec_->pkt_timebase = timeBase_;
		codec_->thread_count = 1;
		if (const int e = avcodec_open2(codec_.get(), codec, nullptr); e < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot open the " + codec->name +
			                         " decoder (" + errorText(e) + ")");
		return {};
	}

	/// The zero of the file's clock, in seconds of presentation time: the
	/// start of its video, as the file capture backend stamps frames (a
	/// cover picture is not video), or of \p audio itself without video.
	double clockZeroS(const AVStream &audio) const
	{
		const int video =
		        av_find_best_stream(format_.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
		const AVStream *zero = &audio;
		if (video >= 0 &&
		    !(format_->streams[video]->disposition & AV_DISPOSITION_ATTACHED_PIC))
			zero = format_->streams[video];
		return zero->start_time == AV_NOPTS_VALUE
		               ? 0.0
		               : static_cast<double>(zero->start_time) * av_q2d(zero->time_base);
	}

	/// Sets up the resampler from the first frame's format (a stream's
	/// parameters may be missing or change at the first frame).
	Result<void> setUpResampler(const AVFrame &frame)
	{
		AVChannelLayout in {};
		if (frame.ch_layout.order != AV_CHANNEL_ORDER_UNSPEC)
			av_channel_layout_copy(&in, &frame.ch_layout);
		else
			// Channels without a layout (some WAV and AVI files): take the
			// usual one for their count so that they can be mixed down.
			av_channel_layout_default(&in, frame.ch_layout.nb_channels);
		AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
		SwrContext *raw = nullptr;
		const int e = swr_alloc_set_opts2(&raw, &mono, AV_SAMPLE_FMT_FLT, rate_, &in,
		                                  static_cast<AVSampleFormat>(frame.format),
		                                  frame.sample_rate, 0, nullptr);
		av_channel_layout_uninit(&in);
		swr_.reset(raw);
		if (e < 0 || !swr_)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot convert its sound (" +
			                         errorText(e) + ")");
		if (const int e2 = swr_init(swr_.get()); e2 < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot convert its sound (" +
			                         errorText(e2) + ")");
		inRate_ = frame.sample_rate;
		inFormat_ = frame.format;
		inChannels_ = frame.ch_layout.nb_channels;
		return {};
	}

	Result<void> send(const AVPacket *packet)
	{
		if (const int e = avcodec_send_packet(codec_.get(), packet);
		    e < 0 && e != AVERROR_EOF)
			return decodeError(e);
		for (;;) {
			const int e = avcodec_receive_frame(codec_.get(), frame_.get());
			if (e == AVERROR(EAGAIN) || e == AVERROR_EOF)
				return {};
			if (e < 0)
				return decodeError(e);
			const Result<void> ok = convert(*frame_);
			av_frame_unref(frame_.get());
			if (!ok)
				return ok;
		}
	}

	Result<void> decodeError(int e) const
	{
		// A damaged packet is not skipped: the samples after it would move
		// earlier by its length and the offset found would be wrong.
		return makeError(ErrorCode::InvalidData, file_.string() +
		                                                 ": its sound does not decode (" +
		                                                 errorText(e) + ")");
	}

	Result<void> convert(const AVFrame &frame)
	{
		if (frame.nb_samples <= 0)
			return {};
		if (!swr_) {
			if (auto ok = setUpResampler(frame); !ok)
				return ok;
			// After the decoder has dropped the start padding, the
			// frame's timestamp is that of its first sample.
			const std::int64_t pts = frame.pts != AV_NOPTS_VALUE
			                                 ? frame.pts
			                                 : frame.best_effort_timestamp;
			firstS_ = pts == AV_NOPTS_VALUE
			                  ? audioStartS_
			                  : static_cast<double>(pts) * av_q2d(timeBase_);
		} else if (frame.sample_rate != inRate_ || frame.format != inFormat_ ||
		           frame.ch_layout.nb_channels != inChannels_) {
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": its sound changes format part-way");
		}
		return append(const_cast<const std::uint8_t **>(frame.extended_data),
		              frame.nb_samples);
	}

	Result<void> append(const std::uint8_t **in, int count)
	{
		const int room = swr_get_out_samples(swr_.get(), count);
		if (room < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot convert its sound");
		const std::size_t at = samples_.size();
		samples_.resize(at + static_cast<std::size_t>(room));
		auto *out = reinterpret_cast<std::uint8_t *>(samples_.data() + at);
		const int n = swr_convert(swr_.get(), &out, room, in, count);
		if (n < 0)
			return makeError(ErrorCode::InvalidData,
			                 file_.string() + ": cannot convert its sound (" +
			                         errorText(n) + ")");
		samples_.resize(at + static_cast<std::size_t>(n));
		return {};
	}

	/// The resampler holds back the last samples until told the input has
	/// ended.
	Result<void> flushResampler()
	{
		if (!swr_)
			return {};
		for (;;) {
			const std::size_t before = samples_.size();
			if (auto ok = append(nullptr, 0); !ok)
				return ok;
			if (samples_.size() == before)
				return {};
		}
	}

	Result<AudioTrack> finish()
	{
		if (samples_.empty())
			return makeError(
			        ErrorCode::InvalidData,
			        noUsableAudio(file_, "its audio stream decodes to no samples"));
		double energy = 0.0;
		for (const float s : samples_)
			energy += static_cast<double>(s) * s;
		const double rms = std::sqrt(energy / static_cast<double>(samples_.size()));
		if (rms == 0.0)
			return makeError(ErrorCode::InvalidData,
			                 noUsableAudio(file_, "the sound is digital silence"));
		if (!(rms >= kAudioSilenceRms))
			return makeError(
			        ErrorCode::InvalidData,
			        noUsableAudio(file_,
			                      "the sound is silent: RMS " + formatDecibels(rms) +
			                              " dBFS, below the floor of " +
			                              formatDecibels(kAudioSilenceRms) + " dBFS"));
		AudioTrack track;
		track.sampleRate = rate_;
		track.samples = std::move(samples_);
		track.startS = firstS_ - zeroS_;
		track.source = file_.string();
		return track;
	}

	fs::path file_;
	int rate_;
	InputPtr format_;
	CodecPtr codec_;
	SwrPtr swr_;
	FramePtr frame_;
	int stream_ = -1;
	AVRational timeBase_ { 1, 1 };
	double zeroS_ = 0.0;
	double audioStartS_ = 0.0;
	double firstS_ = 0.0;
	int inRate_ = 0;
	int inFormat_ = -1;
	int inChannels_ = 0;
	std::vector<float> samples_;
};

#endif

// ---- GCC-PHAT -------------------------------------------------------------

/// A real signal's spectrum in OpenCV's packed (CCS) layout for one row of
/// even length n: Re0, Re1, Im1, ..., Re(n/2-1), Im(n/2-1), Re(n/2).
std::complex<double> bin(const cv::Mat &ccs, int k)
{
	const auto *p = ccs.ptr<double>();
	return { p[2 * k - 1], p[2 * k] };
}

/// The correlation's value and first two derivatives at one lag.
struct Derivatives {
	double value = 0.0;
	double first = 0.0;
	double second = 0.0;
};

/// The band-limited correlation c(t) = (2/n) sum_k Re(G_k e^{i w_k t}),
/// w_k = 2 pi k / n, and its first two derivatives, at t = k0 + delta.
/// \p g holds bins 1 .. n/2-1 (DC and Nyquist are zero). k0 is applied as
/// an exact integer phase (k k0 mod n), so that large lags lose no
/// precision.
Derivatives correlationAt(const std::vector<std::complex<double>> &g, std::int64_t n,
                          std::int64_t k0, double delta)
{
	const double w = 2.0 * std::numbers::pi / static_cast<double>(n);
	const std::int64_t step = ((k0 % n) + n) % n;
	Derivatives d;
	// The phase e^{i w k (k0 + delta)} advances by a fixed rotation per
	// bin; it is recomputed exactly every 1024 bins so that rounding does
	// not accumulate over millions of bins.
	const std::complex<double> rotation =
	        std::polar(1.0, w * (static_cast<double>(step) + delta));
	std::complex<double> phase;
	for (std::size_t i = 0; i < g.size(); ++i) {
		const auto k = static_cast<std::int64_t>(i) + 1;
		if (i % 1024 == 0) {
			const std::int64_t turns = (k * step) % n;
			phase = std::polar(1.0, w * (static_cast<double>(turns) +
			                             static_cast<double>(k) * delta));
		} else {
			phase *= rotation;
		}
		const std::complex<double> z = g[i] * phase;
		const double wk = w * static_cast<double>(k);
		d.value += z.real();
		d.first -= wk * z.imag();
		d.second -= wk * wk * z.real();
	}
	const double scale = 2.0 / static_cast<double>(n);
	d.value *= scale;
	d.first *= scale;
	d.second *= scale;
	return d;
}

/// A peak of the correlation: its lag in samples and its height.
struct Peak {
	double lag = 0.0;
	double value = 0.0;
};

/// Places the peak found at integer lag \p k0 to a fraction of a sample:
/// Newton's method on the band-limited correlation's derivative, started
/// from a parabola through the three samples around the peak.
Peak refinePeak(const std::vector<std::complex<double>> &g, std::int64_t n, std::int64_t k0,
                double left, double centre, double right)
{
	const double curvature = left - 2.0 * centre + right;
	double delta = curvature < 0.0 ? 0.5 * (left - right) / curvature : 0.0;
	for (int iteration = 0; iteration < 12; ++iteration) {
		const Derivatives d = correlationAt(g, n, k0, delta);
		if (!(d.second < 0.0))
			break;
		const double next = std::clamp(delta - d.first / d.second, -1.0, 1.0);
		const bool done = std::abs(next - delta) < 1e-7;
		delta = next;
		if (done)
			break;
	}
	const double value = correlationAt(g, n, k0, delta).value;
	// Where Newton's method had no hold, the sample itself is the peak.
	if (value < centre)
		return { static_cast<double>(k0), centre };
	return { static_cast<double>(k0) + delta, value };
}

/// The longest transform: three arrays of this many doubles (6 GiB) at most.
constexpr std::int64_t kMaxTransform = std::int64_t { 1 } << 28;

std::int64_t nextPowerOfTwo(std::int64_t v)
{
	std::int64_t p = 2;
	while (p < v)
		p *= 2;
	return p;
}

cv::Mat spectrum(const std::vector<float> &samples, std::int64_t n)
{
	cv::Mat row(1, static_cast<int>(n), CV_64F, cv::Scalar(0.0));
	auto *p = row.ptr<double>();
	for (std::size_t i = 0; i < samples.size(); ++i)
		p[i] = samples[i];
	cv::dft(row, row);
	return row;
}

Result<void> checkTrack(const AudioTrack &track, const char *role)
{
	for (const float s : track.samples)
		if (!std::isfinite(s))
			return makeError(ErrorCode::InvalidArgument,
			                 std::string("audio offset: the ") + role + " track (" +
			                         track.source +
			                         ") has a sample that is not finite");
	const double seconds =
	        static_cast<double>(track.samples.size()) / static_cast<double>(track.sampleRate);
	if (seconds < kAudioMinTrackS)
		return makeError(
		        ErrorCode::InvalidData,
		        noUsableAudio(
		                track.source.empty() ? std::string(role) + " track" : track.source,
		                "the " + std::string(role) + " track is " +
		                        formatNumber(seconds, 3) + " s long, shorter than the " +
		                        formatNumber(kAudioMinTrackS, 3) + " s alignment needs"));
	return {};
}

} // namespace

Result<AudioTrack> decodeAudio(const std::filesystem::path &file, int sampleRate)
{
	std::error_code ec;
	if (!fs::exists(file, ec))
		return makeError(ErrorCode::NotFound, file.string() + ": no such file");
	if (fs::is_directory(file, ec))
		return makeError(ErrorCode::InvalidArgument,
		                 file.string() + ": is a folder, not a media file");
	if (sampleRate < 1000 || sampleRate > 384000)
		return makeError(ErrorCode::InvalidArgument,
		                 file.string() + ": sample rate " + std::to_string(sampleRate) +
		                         " Hz is out of range (1000 to 384000)");
#ifdef TS_HAVE_FFMPEG
	return AudioDecoder(file, sampleRate).run();
#else
	return makeError(ErrorCode::Unsupported,
	                 file.string() +
	                         ": decoding sound needs FFmpeg's libraries, which this build "
	                         "does not have");
#endif
}

Result<AudioOffset> estimateAudioOffset(const AudioTrack &reference, const AudioTrack &other,
                                        double maxLagS)
{
	if (reference.sampleRate <= 0 || reference.sampleRate != other.sampleRate)
		return makeError(
		        ErrorCode::InvalidArgument,
		        "audio offset: the tracks' sample rates differ or are not positive (" +
		                std::to_string(reference.sampleRate) + " Hz for " +
		                reference.source + ", " + std::to_string(other.sampleRate) +
		                " Hz for " + other.source + ")");
	if (!(maxLagS > 0.0) || !std::isfinite(maxLagS))
		return makeError(ErrorCode::InvalidArgument,
		                 "audio offset: the largest lag must be positive (got " +
		                         formatNumber(maxLagS, 6) + " s)");
	if (auto ok = checkTrack(reference, "reference"); !ok)
		return std::unexpected(ok.error());
	if (auto ok = checkTrack(other, "other"); !ok)
		return std::unexpected(ok.error());

	const double rate = reference.sampleRate;
	const auto lr = static_cast<std::int64_t>(reference.samples.size());
	const auto lo = static_cast<std::int64_t>(other.samples.size());
	// Lag k pairs reference sample i with other sample i + k; only lags
	// where the tracks overlap can match.
	const auto maxLag = static_cast<std::int64_t>(
	        std::min(std::floor(maxLagS * rate), static_cast<double>(std::max(lr, lo))));
	const std::int64_t lagMin = -std::min(maxLag, lr - 1);
	const std::int64_t lagMax = std::min(maxLag, lo - 1);
	// Linear correlation at lags within +-maxLag is free of wrap-around
	// once n >= max(lr, lo) + maxLag.
	const std::int64_t n = nextPowerOfTwo(std::max(lr, lo) + maxLag);
	if (n > kMaxTransform)
		return makeError(ErrorCode::InvalidArgument,
		                 "audio offset: the tracks are too long to correlate at once (" +
		                         reference.source + ", " + other.source + ")");

	// The whitened cross spectrum G, bins 1 .. n/2-1: kept for the
	// sub-sample refinement, and written back into \p cross (packed) for
	// the inverse transform.
	cv::Mat cross = spectrum(reference.samples, n);
	std::vector<std::complex<double>> g(static_cast<std::size_t>(n / 2 - 1));
	{
		const cv::Mat o = spectrum(other.samples, n);
		// C = conj(R) O: its inverse transform is sum_i r[i] o[i + k].
		double meanMagnitude = 0.0;
		for (std::size_t i = 0; i < g.size(); ++i) {
			const int k = static_cast<int>(i) + 1;
			g[i] = std::conj(bin(cross, k)) * bin(o, k);
			meanMagnitude += std::abs(g[i]);
		}
		meanMagnitude /= static_cast<double>(g.size());
		const double floor = kAudioPhatRegulariser * meanMagnitude + 1e-300;
		auto *p = cross.ptr<double>();
		p[0] = 0.0;
		p[n - 1] = 0.0;
		for (std::size_t i = 0; i < g.size(); ++i) {
			g[i] /= std::abs(g[i]) + floor;
			p[2 * i + 1] = g[i].real();
			p[2 * i + 2] = g[i].imag();
		}
	}
	cv::Mat corr;
	cv::dft(cross, corr, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
	cross.release();
	const auto *c = corr.ptr<double>();
	auto at = [&](std::int64_t lag) { return c[((lag % n) + n) % n]; };

	std::int64_t best = 0;
	double p1 = -1.0;
	for (std::int64_t lag = lagMin; lag <= lagMax; ++lag)
		if (at(lag) > p1) {
			p1 = at(lag);
			best = lag;
		}
	const auto separation = std::max<std::int64_t>(
	        4, static_cast<std::int64_t>(std::ceil(kAudioPeakSeparationS * rate)));
	double p2 = 0.0;
	for (std::int64_t lag = lagMin; lag <= lagMax; ++lag)
		if (std::abs(lag - best) > separation)
			p2 = std::max(p2, at(lag));
	// The peak's height between samples, not that of the nearest sample
	// (which for a delay of half a sample is some 40% lower).
	const Peak peak = refinePeak(g, n, best, at(best - 1), at(best), at(best + 1));
	AudioOffset result;
	result.offsetS = peak.lag / rate + other.startS - reference.startS;
	result.peak = std::clamp(peak.value, 0.0, 1.0);
	result.confidence = peak.value > 0.0 ? std::clamp(1.0 - p2 / peak.value, 0.0, 1.0) : 0.0;
	if (result.confidence < kAudioMinConfidence)
		return makeError(ErrorCode::InvalidData,
		                 other.source + " against " + reference.source +
		                         ": no usable audio (no clear correlation peak within +-" +
		                         formatNumber(maxLagS, 6) + " s: confidence " +
		                         formatNumber(result.confidence, 3) + ", below " +
		                         formatNumber(kAudioMinConfidence, 3) + ")");
	return result;
}

} // namespace timeslice::core
