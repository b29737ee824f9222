// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/shot_audio.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <numbers>
#include <system_error>
#include <vector>

namespace timeslice::effects {

namespace {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;

constexpr std::uint16_t kWavePcm = 1;
constexpr std::uint16_t kWaveFloat = 3;
constexpr std::uint16_t kWaveExtensible = 0xFFFE;

std::uint16_t u16At(const std::vector<unsigned char> &b, std::size_t at)
{
	return static_cast<std::uint16_t>(b[at] | (b[at + 1] << 8));
}

std::uint32_t u32At(const std::vector<unsigned char> &b, std::size_t at)
{
	return static_cast<std::uint32_t>(b[at]) | (static_cast<std::uint32_t>(b[at + 1]) << 8) |
	       (static_cast<std::uint32_t>(b[at + 2]) << 16) |
	       (static_cast<std::uint32_t>(b[at + 3]) << 24);
}

/// One stored sample of \p bytes bytes at \p p as float in [-1, 1].
float sampleAt(const unsigned char *p, std::uint16_t tag, int bytes)
{
	if (tag == kWaveFloat) {
		if (bytes == 4) {
			float f;
			std::memcpy(&f, p, 4);
			return f;
		}
		double d;
		std::memcpy(&d, p, 8);
		return static_cast<float>(d);
	}
	switch (bytes) {
	case 1: // 8-bit WAV is unsigned, centred on 128.
		return static_cast<float>(static_cast<int>(p[0]) - 128) / 128.0f;
	case 2:
		return static_cast<float>(static_cast<std::int16_t>(p[0] | (p[1] << 8))) / 32768.0f;
	case 3: {
		std::int32_t v = p[0] | (p[1] << 8) | (p[2] << 16);
		if (v & 0x800000)
			v -= 0x1000000;
		return static_cast<float>(v) / 8388608.0f;
	}
	default: {
		const std::uint32_t u = static_cast<std::uint32_t>(p[0]) |
		                        (static_cast<std::uint32_t>(p[1]) << 8) |
		                        (static_cast<std::uint32_t>(p[2]) << 16) |
		                        (static_cast<std::uint32_t>(p[3]) << 24);
		return static_cast<float>(static_cast<double>(static_cast<std::int32_t>(u)) /
		                          2147483648.0);
	}
	}
}

/// The sample frame of output frame \p frame's start at \p rate Hz for a
/// clip at \p fps: round(frame * rate / fps), as the clip writers
/// interleave the sound (av_rescale rounds to nearest).
std::int64_t frameStartSample(int frame, int rate, FrameRate fps)
{
	const std::int64_t num = fps.num;
	const std::int64_t scaled = static_cast<std::int64_t>(frame) * rate * fps.den;
	return (scaled + num / 2) / num;
}

/// Scene time of output time \p u for the sound: the time path, and past
/// the last frame's instant the rate at which the path arrived there (the
/// last frame lasts a frame interval like the others).
double soundTime(const Shot &shot, double u)
{
	const double last = shot.outputTime(shot.frames - 1);
	if (u <= last || shot.frames < 2)
		return shot.time.valueAt(u);
	const double before = shot.outputTime(shot.frames - 2);
	const double tLast = shot.time.valueAt(last), tBefore = shot.time.valueAt(before);
	return tLast + (u - last) * (tLast - tBefore) / (last - before);
}

/// Fades [begin, end) of \p samples (interleaved, \p channels) in and out
/// over \p fade sample frames each (raised cosine).
void fadeRun(std::vector<float> &samples, int channels, std::int64_t begin, std::int64_t end,
             std::int64_t fade)
{
	const std::int64_t length = end - begin;
	const std::int64_t n = std::min(fade, length / 2);
	auto scale = [&](std::int64_t frame, float gain) {
		for (int c = 0; c < channels; ++c)
			samples[static_cast<std::size_t>(frame * channels + c)] *= gain;
	};
	if (n == 0) {
		// A single sample frame of sound is a click, not sound.
		for (std::int64_t j = begin; j < end; ++j)
			scale(j, 0.0f);
		return;
	}
	for (std::int64_t i = 0; i < n; ++i) {
		const double s = std::sin(0.5 * std::numbers::pi * (static_cast<double>(i) + 0.5) /
		                          static_cast<double>(n));
		const auto gain = static_cast<float>(s * s);
		scale(begin + i, gain);
		scale(end - 1 - i, gain);
	}
}

} // namespace

core::Result<AudioClip> readWav(const fs::path &file)
{
	std::error_code ec;
	if (!fs::exists(file, ec))
		return makeError(ErrorCode::NotFound, file.string() + ": no such file");
	std::ifstream in(file, std::ios::binary);
	if (!in)
		return makeError(ErrorCode::IoError, file.string() + ": cannot be opened");
	std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
	                                 std::istreambuf_iterator<char>());
	if (in.bad())
		return makeError(ErrorCode::IoError, file.string() + ": cannot be read");
	auto invalid = [&](const std::string &why) {
		return makeError(ErrorCode::InvalidData, file.string() + ": " + why);
	};
	if (bytes.size() < 12 || std::memcmp(bytes.data(), "RIFF", 4) != 0 ||
	    std::memcmp(bytes.data() + 8, "WAVE", 4) != 0)
		return invalid("not a WAV file (no RIFF WAVE header)");
	std::uint16_t tag = 0, channels = 0, bits = 0, blockAlign = 0;
	std::uint32_t rate = 0;
	bool haveFormat = false;
	std::size_t dataAt = 0, dataSize = 0;
	bool haveData = false;
	for (std::size_t at = 12; at + 8 <= bytes.size() && !haveData;) {
		const std::uint32_t size = u32At(bytes, at + 4);
		const std::size_t body = at + 8;
		const std::size_t available = bytes.size() - body;
		if (std::memcmp(bytes.data() + at, "fmt ", 4) == 0) {
			if (size < 16 || available < 16)
				return invalid("its fmt chunk is too short");
			tag = u16At(bytes, body);
			channels = u16At(bytes, body + 2);
			rate = u32At(bytes, body + 4);
			blockAlign = u16At(bytes, body + 12);
			bits = u16At(bytes, body + 14);
			if (tag == kWaveExtensible) {
				if (size < 40 || available < 40)
					return invalid("its WAVE_FORMAT_EXTENSIBLE fmt chunk is "
					               "too short");
				// The sub-format GUID starts with the format tag it stands for.
				tag = u16At(bytes, body + 24);
			}
			haveFormat = true;
		} else if (std::memcmp(bytes.data() + at, "data", 4) == 0) {
			dataAt = body;
			dataSize = std::min<std::size_t>(size, available);
			haveData = true;
		}
		at = body + size + (size & 1u);
	}
	if (!haveFormat)
		return invalid("no fmt chunk");
	if (!haveData)
		return invalid("no data chunk");
	const bool pcm = tag == kWavePcm && (bits == 8 || bits == 16 || bits == 24 || bits == 32);
	const bool real = tag == kWaveFloat && (bits == 32 || bits == 64);
	if (!pcm && !real)
		return invalid("sample format " + std::to_string(tag) + " of " +
		               std::to_string(bits) +
		               " bits is not PCM of 8, 16, 24 or 32 bits or float of 32 or 64");
	if (channels == 0 || rate == 0 || rate > 1'000'000)
		return invalid(std::to_string(channels) + " channels at " + std::to_string(rate) +
		               " Hz is not a sound");
	const int sampleBytes = bits / 8;
	if (blockAlign != channels * sampleBytes)
		return invalid("block size " + std::to_string(blockAlign) + " does not match " +
		               std::to_string(channels) + " channels of " + std::to_string(bits) +
		               " bits");
	AudioClip clip;
	clip.sampleRate = static_cast<int>(rate);
	clip.channels = channels;
	const std::size_t count = dataSize / blockAlign * channels;
	clip.samples.resize(count);
	for (std::size_t i = 0; i < count; ++i)
		clip.samples[i] =
		        sampleAt(bytes.data() + dataAt + i * sampleBytes, tag, sampleBytes);
	return clip;
}

bool frameRunsRealTime(const Shot &shot, int frame)
{
	if (shot.frames < 2 || frame < 0 || frame >= shot.frames)
		return false;
	const int from = frame == shot.frames - 1 ? frame - 1 : frame;
	const double a = shot.outputTime(from), b = shot.outputTime(from + 1);
	constexpr int kParts = 4;
	const double part = (b - a) / kParts;
	double t0 = shot.time.valueAt(a);
	for (int i = 1; i <= kParts; ++i) {
		const double t1 = shot.time.valueAt(i == kParts ? b : a + i * part);
		if (!(std::abs((t1 - t0) / part - 1.0) <= kRealSpeedTolerance))
			return false;
		t0 = t1;
	}
	return true;
}

AudioClip shotSoundTrack(const Shot &shot, const SceneSound &sound)
{
	const FrameRate fps(shot.fps);
	const int rate = sound.audio.sampleRate, channels = sound.audio.channels;
	const auto recorded = static_cast<std::int64_t>(sound.audio.frameCount());
	AudioClip out;
	out.sampleRate = rate;
	out.channels = channels;
	const std::int64_t total = frameStartSample(shot.frames, rate, fps);
	out.samples.assign(static_cast<std::size_t>(total * channels), 0.0f);
	// Runs of sound [begin, end): consecutive output samples from (nearly)
	// consecutive recorded ones; silence, or a jump in the recording,
	// starts a new run.
	std::vector<std::pair<std::int64_t, std::int64_t>> runs;
	std::int64_t previous = -1; ///< The recorded sample of output sample j - 1, or -1.
	auto endRun = [&](std::int64_t j) {
		if (previous >= 0)
			runs.back().second = j;
		previous = -1;
	};
	// Output sample frame j is at j * fps / rate frames into the clip,
	// which frame n shows the shot's frame-n instant of: the shot's output
	// time is that frame position / shot.fps (so the sound follows the
	// pictures where the clip's exact rate differs from shot.fps).
	const double framesPerSample = static_cast<double>(fps.num) /
	                               (static_cast<double>(fps.den) * static_cast<double>(rate));
	for (int n = 0; n < shot.frames; ++n) {
		const std::int64_t begin = frameStartSample(n, rate, fps);
		const std::int64_t end = frameStartSample(n + 1, rate, fps);
		if (!frameRunsRealTime(shot, n)) {
			endRun(begin);
			continue;
		}
		for (std::int64_t j = begin; j < end; ++j) {
			const double u = static_cast<double>(j) * framesPerSample / shot.fps;
			const double at = (soundTime(shot, u) - sound.startS) * rate;
			if (!(at > -0.5 && at < static_cast<double>(recorded) - 0.5)) {
				endRun(j);
				continue;
			}
			const std::int64_t k = std::llround(at);
			if (previous < 0 || std::abs(k - previous - 1) > 1) {
				endRun(j);
				runs.emplace_back(j, j);
			}
			previous = k;
			std::copy_n(sound.audio.samples.begin() + k * channels, channels,
			            out.samples.begin() + j * channels);
		}
	}
	endRun(total);
	const auto fade = static_cast<std::int64_t>(std::llround(kSoundFadeS * rate));
	for (const auto &[begin, end] : runs)
		fadeRun(out.samples, channels, begin, end, fade);
	return out;
}

core::Result<SceneSound> readSceneSound(const core::TakeReader &take, const core::Lattice &lattice,
                                        const std::string &camera)
{
	auto index = take.cameraIndex(camera);
	if (!index)
		return std::unexpected(index.error());
	const std::size_t inLattice = lattice.cameraIndex(camera);
	if (inLattice == core::Lattice::kNoNode)
		return makeError(ErrorCode::InvalidArgument,
		                 "camera '" + camera +
		                         "' is left out of the lattice, so its sound has no "
		                         "place on the take's clock");
	const fs::path wav = take.dir() / camera / "audio.wav";
	std::error_code ec;
	if (!fs::exists(wav, ec))
		return makeError(ErrorCode::NotFound, "camera '" + camera + "' has no sound (" +
		                                              wav.string() + " does not exist)");
	auto audio = readWav(wav);
	if (!audio)
		return std::unexpected(audio.error());
	const core::LatticeCamera &lc = lattice.cameras()[inLattice];
	const core::TakeCamera &tc = take.manifest().cameras[*index];
	SceneSound sound;
	sound.camera = camera;
	sound.audio = std::move(*audio);
	// The difference in integer nanoseconds first: device clocks run to
	// 1e18 ns, past a double's exact integers.
	sound.startS = static_cast<double>(tc.audioStartNs - lc.frames.front().deviceNs) * 1e-9 +
	               lc.alignment.offsetS;
	return sound;
}

std::optional<std::string> defaultSoundCamera(const core::TakeReader &take,
                                              const core::Lattice &lattice, const Shot &shot)
{
	const double s = shot.sAt(0);
	std::optional<std::string> best;
	double bestDistance = 0;
	for (const core::LatticeCamera &c : lattice.cameras()) {
		std::error_code ec;
		if (!fs::is_regular_file(take.dir() / c.id / "audio.wav", ec))
			continue;
		const double distance = std::abs(c.s - s);
		if (!best || distance < bestDistance) {
			best = c.id;
			bestDistance = distance;
		}
	}
	return best;
}

core::Result<std::optional<ShotAudio>> shotAudio(const core::TakeReader &take,
                                                 const core::Lattice &lattice, const Shot &shot,
                                                 const std::string &camera)
{
	std::string id = camera;
	if (id.empty()) {
		auto chosen = defaultSoundCamera(take, lattice, shot);
		if (!chosen)
			return std::optional<ShotAudio> {};
		id = *chosen;
	}
	auto sound = readSceneSound(take, lattice, id);
	if (!sound)
		return std::unexpected(sound.error());
	ShotAudio result;
	result.camera = id;
	result.audio = shotSoundTrack(shot, *sound);
	for (int n = 0; n < shot.frames; ++n)
		result.realTimeFrames += frameRunsRealTime(shot, n) ? 1 : 0;
	return std::optional<ShotAudio>(std::move(result));
}

} // namespace timeslice::effects
