// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A shot's sound: WAV files read back exactly; frames at real-time speed
// copy the recording sample for sample (shifted by the scene time's place on
// the clock), slow motion and frozen time are silent, a stop-start has sound
// only while it runs, the mapping holds to the sample over ten minutes at
// 29.97 fps, runs fade in and out; and on a take written here, the camera
// nearest the shot's first view is chosen and its sound is placed by its
// offset and its audioStartNs.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_support.h"
#include "timeslice/core/alignment.h"
#include "timeslice/core/lattice.h"
#include "timeslice/core/take.h"
#include "timeslice/effects/shot_audio.h"

namespace fs = std::filesystem;
using namespace timeslice::effects;
using timeslice::core::ErrorCode;

namespace {

/// \p frames sample frames of \p channels channels of white noise in
/// [-0.5, 0.5], never exactly 0 (so a copied sample tells from silence).
std::vector<float> noise(std::int64_t frames, int channels, unsigned seed)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(0.01f, 0.5f);
	std::vector<float> out(static_cast<std::size_t>(frames * channels));
	for (std::size_t i = 0; i < out.size(); ++i)
		out[i] = (rng() & 1u) ? u(rng) : -u(rng);
	return out;
}

SceneSound sound(int rate, int channels, double seconds, double startS, unsigned seed = 1)
{
	SceneSound s;
	s.camera = "cam";
	s.audio.sampleRate = rate;
	s.audio.channels = channels;
	s.audio.samples = noise(std::llround(seconds * rate), channels, seed);
	s.startS = startS;
	return s;
}

/// A shot of \p frames frames at \p fps whose time path is \p time (s fixed).
Shot shotWith(int frames, double fps, Path time)
{
	Shot shot;
	shot.width = 16;
	shot.height = 8;
	shot.fps = fps;
	shot.frames = frames;
	shot.camera = Path::constant(0);
	shot.time = std::move(time);
	const auto [lo, hi] = shot.time.range();
	shot.limits = ShotLimits { 0, 2, lo, hi };
	EXPECT_TRUE(shot.validate()) << shot.validate().error().message;
	return shot;
}

/// Scene time running at \p speed from \p start over the shot's frames.
Path run(double start, double speed, int frames, double fps)
{
	const double end = (frames - 1) / fps;
	return Path { { Keyframe { 0, start }, Keyframe { end, start + speed * end } } };
}

/// Output sample frames of frame \p n at \p rate: round(n * rate / fps).
std::int64_t frameStart(int n, int rate, FrameRate fps)
{
	return (static_cast<std::int64_t>(n) * rate * fps.den + fps.num / 2) / fps.num;
}

bool silent(const AudioClip &clip, std::int64_t from, std::int64_t to)
{
	for (std::int64_t i = from * clip.channels; i < to * clip.channels; ++i)
		if (clip.samples[static_cast<std::size_t>(i)] != 0.0f)
			return false;
	return true;
}

/// Writes \p samples (interleaved) as a WAV of \p tag (1 PCM, 3 float) and
/// \p bits, as the recorder lays it out (RIFF, fmt, data).
void writeWav(const fs::path &path, const std::vector<float> &samples, int channels, int rate,
              int tag = 3, int bits = 32)
{
	std::ofstream out(path, std::ios::binary);
	auto u32 = [&](std::uint32_t v) { out.write(reinterpret_cast<const char *>(&v), 4); };
	auto u16 = [&](std::uint16_t v) { out.write(reinterpret_cast<const char *>(&v), 2); };
	const int bytes = bits / 8;
	const auto dataBytes = static_cast<std::uint32_t>(samples.size() * bytes);
	out.write("RIFF", 4);
	u32(36 + dataBytes);
	out.write("WAVEfmt ", 8);
	u32(16);
	u16(static_cast<std::uint16_t>(tag));
	u16(static_cast<std::uint16_t>(channels));
	u32(static_cast<std::uint32_t>(rate));
	u32(static_cast<std::uint32_t>(rate * channels * bytes));
	u16(static_cast<std::uint16_t>(channels * bytes));
	u16(static_cast<std::uint16_t>(bits));
	out.write("data", 4);
	u32(dataBytes);
	for (float x : samples) {
		if (tag == 3) {
			out.write(reinterpret_cast<const char *>(&x), 4);
		} else {
			const auto v = static_cast<std::int16_t>(std::lround(x * 32768.0f));
			out.write(reinterpret_cast<const char *>(&v), 2);
		}
	}
}

} // namespace

TEST(ShotAudio, RealSpeedCopiesTheRecordingSampleForSample)
{
	// 2 s at 25 fps; scene time 1.0 s + u; the sound starts at 0.25 s on the
	// common clock, so output sample j is recorded sample j + 0.75 * rate.
	const Shot shot = shotWith(50, 25, run(1.0, 1.0, 50, 25));
	const SceneSound s = sound(48000, 2, 4.0, 0.25);
	const AudioClip track = shotSoundTrack(shot, s);
	EXPECT_EQ(track.sampleRate, 48000);
	EXPECT_EQ(track.channels, 2);
	ASSERT_EQ(track.frameCount(), 96000u) << "exactly 50 frames / 25 fps";
	for (int n = 0; n < shot.frames; ++n)
		EXPECT_TRUE(frameRunsRealTime(shot, n)) << n;
	const std::int64_t shift = 36000, fade = 240; // 0.75 s, 5 ms
	for (std::int64_t j = fade; j < 96000 - fade; ++j)
		for (int c = 0; c < 2; ++c)
			ASSERT_EQ(track.samples[static_cast<std::size_t>(2 * j + c)],
			          s.audio.samples[static_cast<std::size_t>(2 * (j + shift) + c)])
			        << "sample frame " << j << " channel " << c;
	// The clip's edges fade: from nearly nothing to the full sound.
	for (int c = 0; c < 2; ++c) {
		const auto i = static_cast<std::size_t>(c);
		EXPECT_LT(std::abs(track.samples[i]),
		          0.001f * std::abs(s.audio.samples[2 * shift + i]) + 1e-6f);
		EXPECT_LT(std::abs(track.samples[2 * 95999 + i]),
		          0.001f * std::abs(s.audio.samples[2 * (95999 + shift) + i]) + 1e-6f);
	}
	for (std::int64_t j = 0; j < fade; ++j) {
		const float ratio = track.samples[static_cast<std::size_t>(2 * j)] /
		                    s.audio.samples[static_cast<std::size_t>(2 * (j + shift))];
		EXPECT_GT(ratio, 0.0f);
		EXPECT_LT(ratio, 1.0f);
	}
}

TEST(ShotAudio, SlowMotionAndFrozenTimeAreSilent)
{
	const SceneSound s = sound(16000, 1, 10.0, 0.0);
	for (const double speed : { 0.25, 0.0, 0.9, 1.1 }) {
		const Shot shot = shotWith(
		        40, 25, speed == 0 ? Path::constant(2.0) : run(1.0, speed, 40, 25));
		const AudioClip track = shotSoundTrack(shot, s);
		ASSERT_EQ(track.frameCount(), 25600u);
		EXPECT_TRUE(silent(track, 0, 25600)) << "speed " << speed;
		for (int n = 0; n < shot.frames; ++n)
			EXPECT_FALSE(frameRunsRealTime(shot, n))
			        << "speed " << speed << " frame " << n;
	}
	// One frame has no speed at all.
	const Shot still = shotWith(1, 25, Path::constant(2.0));
	EXPECT_FALSE(frameRunsRealTime(still, 0));
	EXPECT_TRUE(silent(shotSoundTrack(still, s), 0, 640));
}

TEST(ShotAudio, StopStartHasSoundOnlyWhileItRuns)
{
	// Runs from 1.0 s for 1 s, holds at 2.0 s for 1 s, runs on from 2.0 s.
	Path time { { Keyframe { 0, 1.0 }, Keyframe { 1.0, 2.0, Easing::Hold },
		      Keyframe { 2.0, 2.0 }, Keyframe { 3.0, 3.0 } } };
	const Shot shot = shotWith(76, 25, time);
	const int rate = 8000;
	const SceneSound s = sound(rate, 1, 5.0, 0.5);
	const AudioClip track = shotSoundTrack(shot, s);
	ASSERT_EQ(track.frameCount(), 24320u);
	for (int n = 0; n < shot.frames; ++n)
		EXPECT_EQ(frameRunsRealTime(shot, n), n < 25 || n >= 50) << "frame " << n;
	const std::int64_t fade = 40, held = 8000, resumed = 16000; // 1 s and 2 s in
	// Before the stop: t = 1 + j / rate, recorded sample j + 0.5 * rate.
	for (std::int64_t j = fade; j < held - fade; ++j)
		ASSERT_EQ(track.samples[j], s.audio.samples[j + 4000]) << j;
	EXPECT_TRUE(silent(track, held, resumed));
	// After it: t = j / rate, recorded sample j - 0.5 * rate.
	for (std::int64_t j = resumed + fade; j < 24320 - fade; ++j)
		ASSERT_EQ(track.samples[j], s.audio.samples[j - 4000]) << j;
	// Both edges of the stop fade rather than cut.
	EXPECT_LT(std::abs(track.samples[held - 1]),
	          0.01f * std::abs(s.audio.samples[held + 3999]));
	EXPECT_LT(std::abs(track.samples[resumed]),
	          0.01f * std::abs(s.audio.samples[resumed - 4000]));
	EXPECT_GT(std::abs(track.samples[held - fade - 1]), 0.0f);
}

TEST(ShotAudio, SampleExactOverTenMinutesAt2997)
{
	// 29.97 fps is 30000/1001: 266.93 samples per frame at 8 kHz, so any
	// rounding carried from frame to frame would show by the end.
	const FrameRate rate29(30000.0 / 1001.0);
	ASSERT_EQ(rate29, FrameRate(30000, 1001));
	const double fps = 30000.0 / 1001.0;
	const int frames = 17982; // 10 minutes
	const double start = 3.0, startS = -0.4567;
	const Shot shot = shotWith(frames, fps, run(start, 1.0, frames, fps));
	const int rate = 8000;
	const SceneSound s = sound(rate, 1, 610.0, startS, 7);
	const AudioClip track = shotSoundTrack(shot, s);
	const std::int64_t total = frameStart(frames, rate, rate29);
	ASSERT_EQ(static_cast<std::int64_t>(track.frameCount()), total);
	const auto shift = std::llround((start - startS) * rate); // 27653.6 -> 27654
	std::int64_t mismatches = 0;
	for (std::int64_t j = 40; j < total - 40; ++j)
		mismatches += track.samples[j] != s.audio.samples[j + shift];
	EXPECT_EQ(mismatches, 0);
	// The last frames' sound is where the first frames' sound was put.
	const std::int64_t last = frameStart(frames - 2, rate, rate29);
	EXPECT_EQ(track.samples[last], s.audio.samples[last + shift]);
}

TEST(ShotAudio, NearRealSpeedFollowsTheTimePath)
{
	// 1 % fast (within kRealSpeedTolerance): each output sample takes the
	// recorded sample nearest its scene time, so the sound keeps to the
	// pictures instead of drifting 1 % behind them.
	const Shot shot = shotWith(100, 25, run(0.5, 1.01, 100, 25));
	const int rate = 8000;
	const SceneSound s = sound(rate, 1, 6.0, 0.0);
	const AudioClip track = shotSoundTrack(shot, s);
	for (int n = 0; n < shot.frames; ++n)
		ASSERT_TRUE(frameRunsRealTime(shot, n));
	// Up to the last frame, whose sound goes on past the path's last key.
	for (std::int64_t j = 40; j < 99 * 320; ++j) {
		const double t = shot.time.valueAt(static_cast<double>(j) / rate);
		ASSERT_EQ(track.samples[j], s.audio.samples[std::llround(t * rate)]) << j;
	}
}

TEST(ShotAudio, WhereTheRecordingEndsTheTrackFadesToSilence)
{
	// The sound covers scene time 1.5 s to 2.5 s of a shot over 1 s to 3 s.
	const Shot shot = shotWith(50, 25, run(1.0, 1.0, 50, 25));
	const SceneSound s = sound(8000, 1, 1.0, 1.5);
	const AudioClip track = shotSoundTrack(shot, s);
	EXPECT_TRUE(silent(track, 0, 4000));
	EXPECT_TRUE(silent(track, 12000, 16000));
	EXPECT_EQ(track.samples[8000], s.audio.samples[4000]);
	EXPECT_LT(std::abs(track.samples[4000]), 0.01f * std::abs(s.audio.samples[0]));
	EXPECT_LT(std::abs(track.samples[11999]), 0.01f * std::abs(s.audio.samples[7999]));
}

class ShotAudioFiles : public timeslice::test::ScratchDirTest
{
};

TEST_F(ShotAudioFiles, ReadWavReadsFloatAndPcm)
{
	const std::vector<float> stereo = noise(1000, 2, 3);
	writeWav(dir_ / "f.wav", stereo, 2, 44100);
	auto f = readWav(dir_ / "f.wav");
	ASSERT_TRUE(f) << f.error().message;
	EXPECT_EQ(f->sampleRate, 44100);
	EXPECT_EQ(f->channels, 2);
	EXPECT_EQ(f->samples, stereo);

	std::vector<float> mono = { 0.0f, 0.5f, -0.5f, -1.0f, 32767.0f / 32768.0f };
	writeWav(dir_ / "p.wav", mono, 1, 8000, 1, 16);
	auto p = readWav(dir_ / "p.wav");
	ASSERT_TRUE(p) << p.error().message;
	EXPECT_EQ(p->channels, 1);
	EXPECT_EQ(p->samples, mono);

	// A recorder killed while writing: the data chunk says more than is there.
	fs::resize_file(dir_ / "f.wav", 44 + 8 * 500 + 3);
	auto cut = readWav(dir_ / "f.wav");
	ASSERT_TRUE(cut) << cut.error().message;
	EXPECT_EQ(cut->frameCount(), 500u);

	std::ofstream(dir_ / "no.wav") << "RIFF....AVI LIST";
	auto bad = readWav(dir_ / "no.wav");
	ASSERT_FALSE(bad);
	EXPECT_EQ(bad.error().code, ErrorCode::InvalidData);
	EXPECT_NE(bad.error().message.find("no.wav"), std::string::npos);
	auto missing = readWav(dir_ / "missing.wav");
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

TEST_F(ShotAudioFiles, TakeSoundIsPlacedByOffsetAndAudioStart)
{
	using namespace timeslice::core;
	// Three cameras at s = 0, 1, 2, 25 fps on device clocks that start at
	// different times; cam0 and cam2 have sound, cam1 none.
	const std::int64_t firstNs[3] = { 5'000'000'000, 7'000'000'000, 9'000'000'000 };
	// cam0's sound starts 0.2 s after its first frame, cam2's 0.1 s before.
	const std::int64_t audioNs[3] = { 5'200'000'000, 0, 8'900'000'000 };
	TakeManifest m;
	m.name = "take";
	m.startTimeUtc = "2026-12-19T12:00:00Z";
	for (int c = 0; c < 3; ++c) {
		TakeCamera t;
		t.id = "cam" + std::to_string(c);
		t.backend = "file";
		t.format = PixelFormat::Mono8;
		t.width = 8;
		t.height = 6;
		t.rate = 25;
		t.position = c;
		t.audioStartNs = audioNs[c];
		m.cameras.push_back(t);
	}
	const fs::path dir = dir_ / "take";
	{
		auto writer = TakeWriter::create(dir, m);
		ASSERT_TRUE(writer) << writer.error().message;
		std::vector<std::uint8_t> frame(48, 100);
		for (int c = 0; c < 3; ++c)
			for (int k = 0; k < 50; ++k) {
				const std::int64_t ns = firstNs[c] + k * 40'000'000ll;
				ASSERT_TRUE((*writer)
				                    ->camera(static_cast<std::size_t>(c))
				                    .writeFrame(static_cast<std::uint64_t>(k), ns,
				                                ns, frame.data(), frame.size()));
			}
	}
	const int rate = 8000;
	const std::vector<float> sound0 = noise(3 * rate, 1, 10), sound2 = noise(3 * rate, 2, 20);
	writeWav(dir / "cam0" / "audio.wav", sound0, 1, rate);
	writeWav(dir / "cam2" / "audio.wav", sound2, 2, rate);
	auto take = TakeReader::open(dir);
	ASSERT_TRUE(take) << take.error().message;
	TakeAlignment alignment;
	alignment.cameras = { { "cam0", 0.3 }, { "cam1", 0.0 }, { "cam2", 0.1 } };
	auto lattice = Lattice::build(*take, alignment);
	ASSERT_TRUE(lattice) << lattice.error().message;

	auto s0 = readSceneSound(*take, *lattice, "cam0");
	ASSERT_TRUE(s0) << s0.error().message;
	EXPECT_NEAR(s0->startS, 0.5, 1e-12); // 0.2 s after a frame at 0.3 s
	auto s2 = readSceneSound(*take, *lattice, "cam2");
	ASSERT_TRUE(s2) << s2.error().message;
	EXPECT_NEAR(s2->startS, 0.0, 1e-12); // 0.1 s before a frame at 0.1 s
	EXPECT_EQ(s2->audio.channels, 2);

	// A real-speed shot from scene time 0.6 s for 1 s, seen from s = 1.6:
	// cam2 is nearest, its sound at 0.6 s is its sample 0.6 * rate.
	Shot shot = shotWith(26, 25, run(0.6, 1.0, 26, 25));
	shot.camera = Path::constant(1.6);
	EXPECT_EQ(defaultSoundCamera(*take, *lattice, shot), "cam2");
	auto audio = shotAudio(*take, *lattice, shot);
	ASSERT_TRUE(audio) << audio.error().message;
	ASSERT_TRUE(audio->has_value());
	EXPECT_EQ((*audio)->camera, "cam2");
	EXPECT_EQ((*audio)->realTimeFrames, 26);
	ASSERT_EQ((*audio)->audio.frameCount(), 8320u);
	for (std::int64_t j = 40; j < 8320 - 40; ++j)
		for (int c = 0; c < 2; ++c)
			ASSERT_EQ((*audio)->audio.samples[2 * j + c], sound2[2 * (j + 4800) + c])
			        << j;
	// From s = 1 both sounding cameras are as near: the first is taken;
	// asked for, cam0's sound at 0.6 s is its sample 0.1 * rate.
	shot.camera = Path::constant(1.0);
	EXPECT_EQ(defaultSoundCamera(*take, *lattice, shot), "cam0");
	auto chosen = shotAudio(*take, *lattice, shot, "cam0");
	ASSERT_TRUE(chosen && chosen->has_value());
	EXPECT_EQ((*chosen)->audio.samples[4000], sound0[4000 + 800]);

	auto none = shotAudio(*take, *lattice, shot, "cam1");
	ASSERT_FALSE(none);
	EXPECT_EQ(none.error().code, ErrorCode::NotFound);
	EXPECT_NE(none.error().message.find("cam1"), std::string::npos);
	EXPECT_NE(none.error().message.find("audio.wav"), std::string::npos);
	auto unknown = shotAudio(*take, *lattice, shot, "cam9");
	ASSERT_FALSE(unknown);
	EXPECT_EQ(unknown.error().code, ErrorCode::NotFound);

	LatticeOptions without;
	without.exclude = { "cam2" };
	auto smaller = Lattice::build(*take, alignment, without);
	ASSERT_TRUE(smaller) << smaller.error().message;
	auto excluded = shotAudio(*take, *smaller, shot, "cam2");
	ASSERT_FALSE(excluded);
	EXPECT_EQ(excluded.error().code, ErrorCode::InvalidArgument);

	// A take without any sound gives no track at all.
	fs::remove(dir / "cam0" / "audio.wav");
	fs::remove(dir / "cam2" / "audio.wav");
	auto silentTake = shotAudio(*take, *lattice, shot);
	ASSERT_TRUE(silentTake) << silentTake.error().message;
	EXPECT_FALSE(silentTake->has_value());
}
