// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Audio alignment: camcorder-like clips cut at known sample offsets from one
// recording of real sounds, each heard through its own "microphone" and
// stored with its own codec, container and video, are placed within 1 ms;
// files without usable sound are refused clearly; and the GCC-PHAT
// estimator recovers fractional delays built in closed form.
#include "timeslice/core/audio_sync.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::core;

namespace {

constexpr int kSourceRate = 48000; ///< Rate of the long recording the clips are cut from.

/// One camera's clip: where it starts in the long recording (in samples at
/// kSourceRate), what its microphone and room do to the sound (an FFmpeg
/// filter), and how the camera stores it.
struct ClipSpec {
	const char *name;
	int startSample;
	const char *microphone;
	int noiseSeed;
	const char *encoding;
};

// Start offsets chosen to fall between samples at 16 kHz (15059 / 3 =
// 5019.67, ...). Codecs and containers as cameras write them: PCM in
// Matroska, FLAC at 44.1 kHz, AAC in MP4 (whose 1024 samples of encoder
// priming the decoder must drop: left in, they would shift that clip by
// 21 ms), PCM at 32 kHz mono in AVI. The microphones differ in gain and
// colouring, and cam3 hears an 11 ms echo; cam1's low-pass delays its sound
// by its group delay, some 0.06 ms, which is what the offset then finds.
constexpr std::array<ClipSpec, 4> kClips = { {
	{ "cam0.mkv", 0, "anull", 11, "-c:v mpeg4 -q:v 6 -c:a pcm_s16le" },
	{ "cam1.mkv", 15059, "lowpass=f=3500,volume=0.5", 12,
	  "-c:v mpeg4 -q:v 6 -c:a flac -ar 44100" },
	{ "cam2.mp4", 38401, "highpass=f=120,volume=1.5", 13,
	  "-c:v mpeg4 -q:v 6 -c:a aac -b:a 128k" },
	{ "cam3.avi", 60005, "aecho=0.8:0.6:11:0.3", 14,
	  "-c:v mjpeg -q:v 6 -c:a pcm_s16le -ac 1 -ar 32000" },
} };
constexpr int kClipSamples = 153600; ///< 3.2 s at kSourceRate.

/// The freedesktop sound theme's sounds (Debian sound-theme-freedesktop).
fs::path soundTheme()
{
	const fs::path dir("/usr/share/sounds/freedesktop/stereo");
	for (const char *name : { "bell.oga", "complete.oga", "camera-shutter.oga", "message.oga",
	                          "dialog-warning.oga" })
		if (!fs::exists(dir / name))
			return {};
	return dir;
}

bool run(const std::string &command, std::string &log)
{
	const auto result = timeslice::test::runShell(command);
	if (result.exitCode == 0)
		return true;
	log = command + "\n" + result.output;
	return false;
}

/// Camera clips made once for the suite, in a temporary folder, with the
/// ffmpeg command.
class AudioSyncFiles : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		skip_.clear();
		failure_.clear();
		if (timeslice::test::runShell("ffmpeg -version").exitCode != 0) {
			skip_ = "the ffmpeg command is not installed";
			return;
		}
		const fs::path sounds = soundTheme();
		if (sounds.empty()) {
			skip_ = "the freedesktop sound theme (sound-theme-freedesktop) is not "
			        "installed";
			return;
		}
		dir_ = fs::temp_directory_path() /
		       ("timeslice_audio_sync_" + std::to_string(::getpid()));
		fs::remove_all(dir_);
		fs::create_directories(dir_);
		if (!makeRecording(sounds) || !makeClips() || !makeSoundless())
			return;
		// A build without FFmpeg refuses to decode, saying why.
		if (auto probe = decodeAudio(dir_ / kClips[0].name);
		    !probe && probe.error().code == ErrorCode::Unsupported) {
			if (probe.error().message.find("FFmpeg") == std::string::npos)
				failure_ = "unclear message: " + probe.error().message;
			else
				skip_ = "this build has no FFmpeg: " + probe.error().message;
		}
	}

	static void TearDownTestSuite()
	{
		if (!dir_.empty())
			fs::remove_all(dir_);
	}

	void SetUp() override
	{
		if (!skip_.empty())
			GTEST_SKIP() << skip_;
		ASSERT_TRUE(failure_.empty()) << failure_;
	}

	/// The scene as one long 48 kHz stereo recording (4.6 s): five
	/// different sounds at set times over a faint pink-noise room tone.
	static bool makeRecording(const fs::path &sounds)
	{
		const std::array<std::pair<const char *, int>, 5> placed = { {
			{ "bell.oga", 9600 },
			{ "complete.oga", 28800 },
			{ "camera-shutter.oga", 96000 },
			{ "message.oga", 153600 },
			{ "dialog-warning.oga", 182400 },
		} };
		std::string inputs;
		std::string graph;
		std::string mix;
		for (std::size_t i = 0; i < placed.size(); ++i) {
			inputs += " -i '" + (sounds / placed[i].first).string() + "'";
			// Appended piece by piece: GCC 12 reports a false -Wrestrict
			// for "[" + string.
			const std::string n = std::to_string(i);
			graph += '[';
			graph += n;
			graph += "]aresample=48000,aformat=channel_layouts=stereo,adelay=delays=";
			graph += std::to_string(placed[i].second);
			graph += "S:all=1[a";
			graph += n;
			graph += "];";
			mix += "[a";
			mix += n;
			mix += ']';
		}
		graph += "[5]aformat=channel_layouts=stereo[room];" + mix +
		         "[room]amix=inputs=6:normalize=0:duration=longest,atrim=end_sample=220800";
		return run("ffmpeg -nostdin -v error -y" + inputs +
		                   " -f lavfi -i "
		                   "anoisesrc=color=pink:amplitude=0.002:seed=7:sample_rate=48000:"
		                   "duration=4.6 -filter_complex '" +
		                   graph + "' -c:a pcm_s16le '" + (dir_ / "scene.wav").string() +
		                   "'",
		           failure_);
	}

	/// The video of each clip: the OpenCV sample's walking people where
	/// opencv-doc is installed, else FFmpeg's test pattern (the picture
	/// does not matter here, only that the file is a video with sound).
	static std::string videoInput(double startS)
	{
		const fs::path samples = timeslice::test::opencvSamples();
		if (!samples.empty() && fs::exists(samples / "vtest.avi"))
			return "-ss " + std::to_string(startS) + " -i '" +
			       (samples / "vtest.avi").string() + "'";
		return "-f lavfi -i testsrc=size=320x240:rate=10";
	}

	/// Cuts each camera's clip from the recording with sample accuracy
	/// (atrim on sample numbers), adds its microphone's colouring and its
	/// own self noise, and muxes it with video.
	static bool makeClips()
	{
		for (const ClipSpec &clip : kClips) {
			const std::string cut =
			        "atrim=start_sample=" + std::to_string(clip.startSample) +
			        ":end_sample=" + std::to_string(clip.startSample + kClipSamples);
			const std::string graph =
			        "[0:a]" + cut + ",asetpts=PTS-STARTPTS," + clip.microphone +
			        "[heard];[2]aformat=channel_layouts=stereo[self];"
			        "[heard][self]amix=inputs=2:normalize=0:duration=shortest[a];"
			        "[1:v]trim=duration=3.2,setpts=PTS-STARTPTS,scale=320:240[v]";
			if (!run("ffmpeg -nostdin -v error -y -i '" +
			                 (dir_ / "scene.wav").string() + "' " +
			                 videoInput(clip.startSample / double(kSourceRate)) +
			                 " -f lavfi -i "
			                 "anoisesrc=color=white:amplitude=0.003:seed=" +
			                 std::to_string(clip.noiseSeed) +
			                 ":sample_rate=48000:duration=3.2 -filter_complex '" +
			                 graph + "' -map '[v]' -map '[a]' " + clip.encoding + " '" +
			                 (dir_ / clip.name).string() + "'",
			         failure_))
				return false;
		}
		// cam1 again, its sound starting 0.25 s after its picture (as a
		// camera whose audio path starts late writes it).
		return run("ffmpeg -nostdin -v error -y -i '" + (dir_ / kClips[1].name).string() +
		                   "' -itsoffset 0.25 -i '" + (dir_ / kClips[1].name).string() +
		                   "' -map 0:v -map 1:a -c copy '" +
		                   (dir_ / "cam1_late.mkv").string() + "'",
		           failure_);
	}

	/// A clip with no audio stream, one whose sound is digital silence, and
	/// one with a faint hiss (some -100 dBFS, stored as float) below the
	/// silence floor.
	static bool makeSoundless()
	{
		const std::string video = "-f lavfi -i testsrc=size=160x120:rate=10:duration=1";
		return run("ffmpeg -nostdin -v error -y " + video + " -an -c:v mpeg4 '" +
		                   (dir_ / "mute.mp4").string() + "'",
		           failure_) &&
		       run("ffmpeg -nostdin -v error -y " + video +
		                   " -f lavfi -i anullsrc=r=48000:cl=stereo -t 1 -c:v mpeg4 -c:a "
		                   "pcm_s16le '" +
		                   (dir_ / "silent.mkv").string() + "'",
		           failure_) &&
		       run("ffmpeg -nostdin -v error -y " + video +
		                   " -f lavfi -i "
		                   "anoisesrc=amplitude=0.00002:seed=3:sample_rate=48000:duration="
		                   "1 "
		                   "-c:v mpeg4 -c:a pcm_f32le '" +
		                   (dir_ / "hiss.mkv").string() + "'",
		           failure_);
	}

	static std::string skip_;
	static std::string failure_;
	static fs::path dir_;
};

std::string AudioSyncFiles::skip_;
std::string AudioSyncFiles::failure_;
fs::path AudioSyncFiles::dir_;

/// True offset of clip b against reference clip a: a later start is a
/// negative offset (see AudioOffset).
double trueOffsetS(const ClipSpec &a, const ClipSpec &b)
{
	return (a.startSample - b.startSample) / double(kSourceRate);
}

TEST_F(AudioSyncFiles, ClipsOfTheSameSceneAlignWithinAMillisecond)
{
	std::vector<AudioTrack> tracks;
	for (const ClipSpec &clip : kClips) {
		auto track = decodeAudio(dir_ / clip.name);
		ASSERT_TRUE(track) << track.error().message;
		EXPECT_EQ(track->sampleRate, 16000);
		EXPECT_EQ(track->source, (dir_ / clip.name).string());
		// 3.2 s of sound starting with the picture. AAC's priming, were it
		// left in, would add 341 samples at the start.
		EXPECT_NEAR(static_cast<double>(track->samples.size()), 51200.0, 8.0) << clip.name;
		EXPECT_NEAR(track->startS, 0.0, 1e-6) << clip.name;
		tracks.push_back(std::move(*track));
	}
	// Every pair, both ways round.
	for (std::size_t a = 0; a < kClips.size(); ++a)
		for (std::size_t b = 0; b < kClips.size(); ++b) {
			if (a == b)
				continue;
			auto offset = estimateAudioOffset(tracks[a], tracks[b]);
			ASSERT_TRUE(offset) << offset.error().message;
			const double truth = trueOffsetS(kClips[a], kClips[b]);
			const double errorMs = 1e3 * (offset->offsetS - truth);
			std::cout << "[          ] " << kClips[b].name << " against "
			          << kClips[a].name << ": offset " << offset->offsetS
			          << " s, truth " << truth << " s, error " << errorMs
			          << " ms, confidence " << offset->confidence << ", peak "
			          << offset->peak << "\n";
			EXPECT_NEAR(offset->offsetS, truth, 1e-3)
			        << kClips[b].name << " against " << kClips[a].name;
			EXPECT_GE(offset->confidence, kAudioMinConfidence);
		}
}

TEST_F(AudioSyncFiles, ALaterCameraHasANegativeOffset)
{
	auto first = decodeAudio(dir_ / kClips[0].name);
	auto later = decodeAudio(dir_ / kClips[3].name);
	ASSERT_TRUE(first && later);
	auto offset = estimateAudioOffset(*first, *later);
	ASSERT_TRUE(offset) << offset.error().message;
	// cam3 started recording 1.25 s after cam0: a sound at 2 s on cam0's
	// clock is at 0.75 s on cam3's.
	EXPECT_LT(offset->offsetS, -1.2);
	auto back = estimateAudioOffset(*later, *first);
	ASSERT_TRUE(back);
	EXPECT_NEAR(back->offsetS, -offset->offsetS, 1e-4);
}

TEST_F(AudioSyncFiles, ASoundThatStartsAfterThePictureIsOnThePicturesClock)
{
	auto reference = decodeAudio(dir_ / kClips[0].name);
	auto late = decodeAudio(dir_ / "cam1_late.mkv");
	ASSERT_TRUE(reference && late);
	EXPECT_NEAR(late->startS, 0.25, 1e-6);
	auto offset = estimateAudioOffset(*reference, *late);
	ASSERT_TRUE(offset) << offset.error().message;
	// Each sound is 0.25 s later on cam1_late's clock than on cam1's.
	EXPECT_NEAR(offset->offsetS, trueOffsetS(kClips[0], kClips[1]) + 0.25, 1e-3);
}

TEST_F(AudioSyncFiles, AnAudioFileDecodesWhole)
{
	// The 4.6 s scene at 48 kHz stereo (PCM in WAV), and a Vorbis sound.
	auto scene = decodeAudio(dir_ / "scene.wav");
	ASSERT_TRUE(scene) << scene.error().message;
	EXPECT_EQ(scene->samples.size(), 220800u / 3);
	EXPECT_EQ(scene->startS, 0.0);
	auto bell = decodeAudio(soundTheme() / "complete.oga", 8000);
	ASSERT_TRUE(bell) << bell.error().message;
	EXPECT_EQ(bell->sampleRate, 8000);
	EXPECT_NEAR(static_cast<double>(bell->samples.size()), 1.088934 * 8000, 2.0);
}

TEST_F(AudioSyncFiles, AVideoWithoutAudioStreamHasNoUsableAudio)
{
	auto track = decodeAudio(dir_ / "mute.mp4");
	ASSERT_FALSE(track);
	EXPECT_EQ(track.error().code, ErrorCode::InvalidData);
	EXPECT_NE(track.error().message.find("no usable audio"), std::string::npos)
	        << track.error().message;
	EXPECT_NE(track.error().message.find("mute.mp4"), std::string::npos)
	        << track.error().message;
}

TEST_F(AudioSyncFiles, ASilentTrackHasNoUsableAudio)
{
	for (const char *name : { "silent.mkv", "hiss.mkv" }) {
		auto track = decodeAudio(dir_ / name);
		ASSERT_FALSE(track) << name;
		EXPECT_EQ(track.error().code, ErrorCode::InvalidData);
		EXPECT_NE(track.error().message.find("no usable audio"), std::string::npos)
		        << track.error().message;
		EXPECT_NE(track.error().message.find(name), std::string::npos)
		        << track.error().message;
		std::cout << "[          ] " << track.error().message << "\n";
	}
}

TEST_F(AudioSyncFiles, AFolderIsNotAMediaFile)
{
	auto track = decodeAudio(dir_);
	ASSERT_FALSE(track);
	EXPECT_EQ(track.error().code, ErrorCode::InvalidArgument);
}

TEST_F(AudioSyncFiles, AFileThatIsNotMediaIsInvalidData)
{
	const fs::path text = dir_ / "notes.mp4";
	std::ofstream(text) << "not a video\n";
	auto track = decodeAudio(text);
	ASSERT_FALSE(track);
	EXPECT_EQ(track.error().code, ErrorCode::InvalidData);
	EXPECT_NE(track.error().message.find("notes.mp4"), std::string::npos);
}

TEST(AudioSync, AMissingFileIsNotFound)
{
	auto track = decodeAudio("no_such_dir/no_such_clip.mp4");
	ASSERT_FALSE(track);
	EXPECT_EQ(track.error().code, ErrorCode::NotFound);
	EXPECT_NE(track.error().message.find("no_such_clip.mp4"), std::string::npos);
}

TEST_F(AudioSyncFiles, AnOutOfRangeSampleRateIsRefused)
{
	auto track = decodeAudio(dir_ / kClips[0].name, 10);
	ASSERT_FALSE(track);
	EXPECT_EQ(track.error().code, ErrorCode::InvalidArgument);
}

// ---- Closed-form checks on synthetic signals --------------------------

constexpr int kRate = 16000;

/// White Gaussian noise of \p length samples, deterministic for \p seed.
std::vector<double> noise(int length, std::uint64_t seed, double sigma)
{
	cv::RNG rng(seed);
	std::vector<double> v(static_cast<std::size_t>(length));
	for (double &x : v)
		x = rng.gaussian(sigma);
	return v;
}

/// A 1 s band-limited noise burst (Hann-tapered over 50 ms at each end) in
/// the middle of 32768 samples, and the same burst delayed by \p delay
/// samples, exactly: the delay is a linear phase e^{-i w d} applied to the
/// spectrum. The band ends smoothly (flat to 0.8 of Nyquist, a raised
/// cosine to zero at 0.95), so the burst stays compact in time and neither
/// wraps around the buffer nor is cut short by a longer transform. Returned
/// as {reference, delayed}.
std::pair<std::vector<double>, std::vector<double>> delayedBurst(double delay)
{
	constexpr int n = 32768;
	constexpr int begin = 8000;
	constexpr int length = 16000;
	constexpr int taper = 800;
	const std::vector<double> burst = noise(length, 5, 0.2);
	cv::Mat x(1, n, CV_64F, cv::Scalar(0.0));
	for (int i = 0; i < length; ++i) {
		const int edge = std::min(i, length - 1 - i);
		const double w =
		        edge >= taper ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * edge / taper);
		x.at<double>(0, begin + i) = w * burst[static_cast<std::size_t>(i)];
	}
	cv::Mat spectrum;
	cv::dft(x, spectrum, cv::DFT_COMPLEX_OUTPUT);
	cv::Mat delayed = spectrum.clone();
	for (int k = 0; k < n; ++k) {
		const int f = k <= n / 2 ? k : k - n; // signed frequency
		const std::complex<double> z(spectrum.at<cv::Vec2d>(0, k)[0],
		                             spectrum.at<cv::Vec2d>(0, k)[1]);
		const double band = std::abs(f) / (n / 2.0);
		const double gain =
		        band <= 0.8 ? 1.0
		        : band >= 0.95
		                ? 0.0
		                : 0.5 + 0.5 * std::cos(std::numbers::pi * (band - 0.8) / 0.15);
		const std::complex<double> shifted =
		        gain * z * std::polar(1.0, -2.0 * std::numbers::pi * f * delay / n);
		spectrum.at<cv::Vec2d>(0, k) = { gain * z.real(), gain * z.imag() };
		delayed.at<cv::Vec2d>(0, k) = { shifted.real(), shifted.imag() };
	}
	cv::Mat a;
	cv::Mat b;
	cv::dft(spectrum, a, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
	cv::dft(delayed, b, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
	return { std::vector<double>(a.begin<double>(), a.end<double>()),
		 std::vector<double>(b.begin<double>(), b.end<double>()) };
}

AudioTrack track(const std::vector<double> &samples, const char *source)
{
	AudioTrack t;
	t.sampleRate = kRate;
	t.samples.assign(samples.begin(), samples.end());
	t.source = source;
	return t;
}

TEST(AudioSync, AFractionalDelayIsRecoveredToAFewHundredthsOfASample)
{
	for (const double delay : { 37.4, -37.4, 0.5, 1203.77 }) {
		const auto [a, b] = delayedBurst(delay);
		auto offset = estimateAudioOffset(track(a, "a"), track(b, "b"));
		ASSERT_TRUE(offset) << offset.error().message;
		// b hears each sound of a delay samples later: offset = +delay / rate.
		std::cout << "[          ] delay " << delay << " samples: error "
		          << offset->offsetS * kRate - delay << " samples, peak " << offset->peak
		          << "\n";
		EXPECT_NEAR(offset->offsetS * kRate, delay, 0.05);
		EXPECT_GT(offset->confidence, 0.9);
		// Every bin in the band agrees with the delay; the 5% beyond it
		// carry nothing. The peak is the share of the spectrum that agrees.
		EXPECT_GT(offset->peak, 0.8);
		EXPECT_LE(offset->peak, 1.0);
	}
}

TEST(AudioSync, DifferentMicrophonesAndNoiseStillGiveTheDelay)
{
	// The other camera's microphone: a zero-phase low-pass (1/4, 1/2, 1/4,
	// no delay of its own), a third of the gain, and each camera's own
	// noise 20 dB below the sound. PHAT discards the colouring and gain.
	const double delay = 37.4;
	auto [a, b] = delayedBurst(delay);
	std::vector<double> coloured(b.size(), 0.0);
	for (std::size_t i = 1; i + 1 < b.size(); ++i)
		coloured[i] = 0.3 * (0.25 * b[i - 1] + 0.5 * b[i] + 0.25 * b[i + 1]);
	const auto noiseA = noise(static_cast<int>(a.size()), 21, 0.02);
	const auto noiseB = noise(static_cast<int>(b.size()), 22, 0.006);
	for (std::size_t i = 0; i < a.size(); ++i) {
		a[i] += noiseA[i];
		coloured[i] += noiseB[i];
	}
	auto offset = estimateAudioOffset(track(a, "a"), track(coloured, "b"));
	ASSERT_TRUE(offset) << offset.error().message;
	std::cout << "[          ] delay " << delay << " samples through another microphone: error "
	          << offset->offsetS * kRate - delay << " samples, confidence "
	          << offset->confidence << "\n";
	EXPECT_NEAR(offset->offsetS * kRate, delay, 0.05);
	EXPECT_GT(offset->confidence, 0.5);
}

TEST(AudioSync, TheOffsetIsOtherClockMinusReferenceClock)
{
	// A click at reference sample 4000 and other sample 4800, over noise:
	// heard 50 ms later on the other clock.
	auto ref = noise(16000, 31, 0.001);
	auto other = noise(16000, 32, 0.001);
	const auto click = noise(64, 33, 0.5);
	for (std::size_t i = 0; i < click.size(); ++i) {
		ref[4000 + i] += click[i];
		other[4800 + i] += click[i];
	}
	AudioTrack r = track(ref, "ref");
	AudioTrack o = track(other, "other");
	auto offset = estimateAudioOffset(r, o);
	ASSERT_TRUE(offset) << offset.error().message;
	EXPECT_NEAR(offset->offsetS, 0.05, 1e-6);
	auto back = estimateAudioOffset(o, r);
	ASSERT_TRUE(back);
	EXPECT_NEAR(back->offsetS, -0.05, 1e-6);
	// The tracks' own start times are part of their clocks.
	r.startS = 1.0;
	o.startS = 3.0;
	auto started = estimateAudioOffset(r, o);
	ASSERT_TRUE(started);
	EXPECT_NEAR(started->offsetS, 2.05, 1e-6);
}

TEST(AudioSync, ALagBeyondTheSearchRangeIsNotFound)
{
	// other[i + 24000] = reference[i]: an offset of +1.5 s.
	const auto scene = noise(72000, 41, 0.1);
	const std::vector<double> ref(scene.begin() + 24000, scene.end());
	const std::vector<double> other(scene.begin(), scene.begin() + 48000);
	auto far = estimateAudioOffset(track(ref, "ref"), track(other, "other"), 1.0);
	ASSERT_FALSE(far);
	EXPECT_EQ(far.error().code, ErrorCode::InvalidData);
	EXPECT_NE(far.error().message.find("no usable audio"), std::string::npos)
	        << far.error().message;
	auto wide = estimateAudioOffset(track(ref, "ref"), track(other, "other"), 2.0);
	ASSERT_TRUE(wide) << wide.error().message;
	EXPECT_NEAR(wide->offsetS, 1.5, 1e-6);
}

TEST(AudioSync, UnrelatedSoundHasNoClearPeak)
{
	auto offset = estimateAudioOffset(track(noise(32000, 51, 0.1), "a"),
	                                  track(noise(32000, 52, 0.1), "b"));
	ASSERT_FALSE(offset);
	EXPECT_EQ(offset.error().code, ErrorCode::InvalidData);
	EXPECT_NE(offset.error().message.find("no usable audio"), std::string::npos);
}

TEST(AudioSync, ShortTracksAndMismatchedRatesAreRefused)
{
	const auto longEnough = noise(16000, 61, 0.1);
	const auto tooShort = noise(7000, 62, 0.1);
	auto shortResult = estimateAudioOffset(track(longEnough, "a"), track(tooShort, "b"));
	ASSERT_FALSE(shortResult);
	EXPECT_EQ(shortResult.error().code, ErrorCode::InvalidData);
	EXPECT_NE(shortResult.error().message.find("no usable audio"), std::string::npos);

	AudioTrack other = track(longEnough, "b");
	other.sampleRate = 48000;
	auto rates = estimateAudioOffset(track(longEnough, "a"), other);
	ASSERT_FALSE(rates);
	EXPECT_EQ(rates.error().code, ErrorCode::InvalidArgument);

	auto lag = estimateAudioOffset(track(longEnough, "a"), track(longEnough, "b"), 0.0);
	ASSERT_FALSE(lag);
	EXPECT_EQ(lag.error().code, ErrorCode::InvalidArgument);
}

TEST(AudioSync, TheResultDoesNotDependOnThreadCount)
{
	const auto [a, b] = delayedBurst(37.4);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	auto one = estimateAudioOffset(track(a, "a"), track(b, "b"));
	cv::setNumThreads(std::max(threads, 4));
	auto many = estimateAudioOffset(track(a, "a"), track(b, "b"));
	cv::setNumThreads(threads);
	ASSERT_TRUE(one && many);
	EXPECT_EQ(one->offsetS, many->offsetS);
	EXPECT_EQ(one->confidence, many->confidence);
}

} // namespace

// The same clips as camcorder files of one take: `timeslice import` keeps
// each file's sound on its own clock, and `timeslice align --method audio`
// places the cameras on the common clock by it.
TEST_F(AudioSyncFiles, AnImportedTakeIsAlignedByItsSound)
{
	const fs::path bin = timeslice::test::builtProgram();
	if (!fs::exists(bin))
		GTEST_SKIP() << "the timeslice program is not built (" << bin << ")";
	const fs::path take = dir_ / "imported";
	fs::remove_all(take);
	std::string files;
	for (const ClipSpec &clip : kClips)
		files += " '" + (dir_ / clip.name).string() + "'";
	const auto imported = timeslice::test::runShell(bin.string() + " import" + files +
	                                                " --out '" + take.string() + "'");
	ASSERT_EQ(imported.exitCode, 0) << imported.output;
	const auto aligned = timeslice::test::runShell(
	        bin.string() + " align '" + take.string() + "' --method audio --json", true);
	ASSERT_EQ(aligned.exitCode, 0) << aligned.output;
	const nlohmann::json j = nlohmann::json::parse(aligned.output);
	ASSERT_EQ(j["cameras"].size(), kClips.size()) << aligned.output;
	for (const auto &cam : j["cameras"]) {
		const std::string id = cam["id"];
		const auto clip =
		        std::find_if(kClips.begin(), kClips.end(), [&](const ClipSpec &c) {
			        return fs::path(c.name).stem() == id;
		        });
		ASSERT_NE(clip, kClips.end()) << id;
		// A camera that started later sits later on the common clock, which
		// starts with the earliest (cam0).
		const double truthMs = 1e3 * clip->startSample / kSourceRate;
		EXPECT_EQ(cam["method"], "audio") << id;
		EXPECT_NEAR(cam["offset_ms"].get<double>(), truthMs, 1.0) << id;
		std::cout << "[          ] " << id << ": offset " << cam["offset_ms"]
		          << " ms, truth " << truthMs << " ms\n";
	}
}
