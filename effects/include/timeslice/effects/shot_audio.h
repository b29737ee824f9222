// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A shot's sound: the take's recorded sound passed through in sync where the
// shot runs at real-time speed, silence where it does not (slow motion, a
// frozen moment, the held part of a stop-start).
//
// A camera's sound is <take>/<id>/audio.wav. Its first sample frame lies at
// TakeCamera::audioStartNs on the camera's device clock, which puts sample i
// on the take's common clock (alignment.h) at
//
//   T(i) = (audioStartNs - device(c, 0)) / 1e9 + offset(c) + i / rate
//
// with device(c, 0) the device time of the camera's first frame and
// offset(c) its alignment offset: the same clock as the lattice's frame
// times, so the sound stays with the pictures whichever way the take was
// aligned.
//
// The shot's track has the clip's length exactly: frame n's sound occupies
// the sample frames from round(n * rate / fps) to round((n + 1) * rate / fps)
// (fps the exact FrameRate of the clip, as the clip writers present the
// frames). Output sample frame j plays at output time j / rate; in a frame
// that runs at real speed (frameRunsRealTime()) it takes the recorded sample
// frame nearest to the time path's scene time there, so a path that runs at
// exactly real speed copies the recording sample for sample, shifted by one
// whole number of samples, and every sample's place is computed from the
// path itself (nothing is accumulated from frame to frame: no drift however
// long the shot). Elsewhere, and where the recording does not reach, the
// track is silent. Each run of sound fades in and out over kSoundFadeS (a
// raised cosine), so its cut edges do not click.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "timeslice/core/lattice.h"
#include "timeslice/core/result.h"
#include "timeslice/core/take.h"
#include "timeslice/effects/clip_writer.h"
#include "timeslice/effects/shot.h"

namespace timeslice::effects {

/// \brief How far the time path's rate dt/du may be from 1 over every
/// quarter of a frame for the frame to count as real-time speed (2 %).
inline constexpr double kRealSpeedTolerance = 0.02;

/// \brief The fade at each edge of a run of sound, seconds (a run shorter
/// than two fades fades over half its length each way).
inline constexpr double kSoundFadeS = 0.005;

/// \brief A camera's recorded sound on the take's common clock.
struct SceneSound {
	std::string camera; ///< Camera id.
	/// The whole track as recorded: its rate, its channels, its samples.
	AudioClip audio;
	/// Common-clock time of the track's first sample frame, seconds.
	double startS = 0;
};

/// \brief Reads a WAV file: PCM of 8, 16, 24 or 32 bits, or IEEE float of
/// 32 or 64 bits (the recorder and `timeslice import` write 32-bit float),
/// plain or WAVE_FORMAT_EXTENSIBLE, any channel count and rate, samples as
/// float in [-1, 1] (integers divided by 2^(bits - 1)), interleaved as
/// stored. A data chunk whose size runs past the file's end is read to the
/// end (a recorder killed while writing it).
///
/// core::decodeAudio() reads any media file but downmixes to mono,
/// resamples and refuses quiet tracks: right for alignment, wrong for
/// passing a take's sound through.
/// \retval core::ErrorCode::NotFound \p file does not exist.
/// \retval core::ErrorCode::IoError It cannot be read.
/// \retval core::ErrorCode::InvalidData Not a RIFF WAVE file, no fmt or
///         data chunk, a sample format other than those above, no channels
///         or no rate; the message names \p file.
core::Result<AudioClip> readWav(const std::filesystem::path &file);

/// \brief Whether output frame \p frame of \p shot runs at real-time speed:
/// over each quarter of the interval from the frame's instant to the next
/// frame's, the time path advances 1 +- kRealSpeedTolerance scene seconds
/// per output second (a held or jumping time fails). The last frame has no
/// next one: it counts as the frame before it does (the clip goes on at the
/// speed it arrived with). A shot of one frame never runs.
/// \context Requires a shot that passes Shot::validate().
bool frameRunsRealTime(const Shot &shot, int frame);

/// \brief The sound track of \p shot from \p sound, as described at the top
/// of this file: sound.audio's rate and channels, exactly as long as the
/// clip (shot.frames at FrameRate(shot.fps)).
/// \context Requires a shot that passes Shot::validate() and a sound with
///          a rate > 0 and channels > 0.
AudioClip shotSoundTrack(const Shot &shot, const SceneSound &sound);

/// \brief Camera \p camera's sound (<take>/<camera>/audio.wav), placed on
/// the common clock of \p lattice.
/// \retval core::ErrorCode::NotFound The take has no such camera (the
///         message lists its ids), or the camera has no sound (the message
///         names the missing file).
/// \retval core::ErrorCode::InvalidArgument The camera is not in the
///         lattice (left out with --exclude).
/// \retval As readWav().
core::Result<SceneSound> readSceneSound(const core::TakeReader &take, const core::Lattice &lattice,
                                        const std::string &camera);

/// \brief The camera whose sound \p shot gets by default: of the lattice's
/// cameras with an audio.wav, the one whose s is nearest the camera path at
/// the shot's first frame (the first of them on a tie); none when no camera
/// has sound.
std::optional<std::string> defaultSoundCamera(const core::TakeReader &take,
                                              const core::Lattice &lattice, const Shot &shot);

/// \brief A shot's sound track and where it came from.
struct ShotAudio {
	std::string camera; ///< The camera whose sound it is.
	AudioClip audio; ///< As shotSoundTrack().
	int realTimeFrames = 0; ///< Frames that run at real-time speed (frameRunsRealTime()).
};

/// \brief The sound track of \p shot from \p camera's sound, or (when
/// \p camera is empty) from defaultSoundCamera()'s; none when \p camera is
/// empty and no camera has sound. A shot that never runs at real-time
/// speed gets a silent track (the clip still has sound, all silence).
/// \retval As readSceneSound().
core::Result<std::optional<ShotAudio>> shotAudio(const core::TakeReader &take,
                                                 const core::Lattice &lattice, const Shot &shot,
                                                 const std::string &camera = {});

} // namespace timeslice::effects
