// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shot presets: the effects of the seed paper's chapter 7 (after Taylor and
// MacLeod's terms) written as shots. Each preset takes the lattice's extent
// (a ShotContext) and an options struct, and returns a shot whose paths and
// exposure windows stay inside the lattice: every key inside [first camera,
// last camera] x [tMin, tMax], and each exposure's windows placed so that no
// frame's window reaches past the time span (the paths are shortened to
// make room for them). Options that would leave the lattice are refused
// with ErrorCode::InvalidArgument, naming the option and the range; only
// timeRamp() clips, because its length follows from the speeds.
//
// Times: "output" seconds run from the shot's start (frame n at n / fps),
// "scene" seconds are on the take's common clock. A speed is scene seconds
// per output second (1: real time, 0.25: four times slower). An fps of 0
// asks for the recording's rate: the cameras' median nominal rate
// (ContextCamera::rate), or where none is known 1 / frameInterval rounded
// to 0.001 fps. A shot lasting D output seconds has floor(D fps) + 1
// frames, so its first frame is at the paths' start and its last at their
// end.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "timeslice/core/lattice.h"
#include "timeslice/core/result.h"
#include "timeslice/core/take.h"
#include "timeslice/effects/shot.h"

namespace timeslice::effects {

/// \brief One camera of a ShotContext.
struct ContextCamera {
	std::string id;
	double s = 0; ///< Rig coordinate (LatticeCamera::s).
	/// Nominal frames per second (TakeCamera::rate); 0 if unknown.
	double rate = 0;
	/// Its frames' times on the common clock, seconds, increasing.
	/// restoration() and frameRateConversion() need them; other presets
	/// do not read them.
	std::vector<double> times;
};

/// \brief What a preset knows of the lattice: its take, output size,
/// cameras and spans.
struct ShotContext {
	TakeRef take;
	int width = 0; ///< The cameras' frame size, pixels (the output size).
	int height = 0;
	std::vector<ContextCamera> cameras; ///< In rig order.
	double tMin = 0; ///< Common time span (Lattice::commonTimeRange()), seconds.
	double tMax = 0;
	/// The cameras' median frame interval, seconds (0 when the cameras
	/// hold one frame each).
	double frameInterval = 0;

	/// \brief The limits of shots for this context: s from the smallest to
	/// the largest camera coordinate, t over [tMin, tMax].
	ShotLimits limits() const;

	/// \brief Checks the context: a size > 0, at least one camera, unique
	/// ids, finite coordinates, tMin <= tMax, frameInterval >= 0, each
	/// camera's times finite and increasing.
	/// \retval core::ErrorCode::InvalidArgument Otherwise; the message says which.
	core::Result<void> check() const;
};

/// \brief The context of \p lattice, built from \p take: the take's folder,
/// name and start time, the cameras' size, ids, places, nominal rates and
/// frame times, the common time span and the median of the cameras' median
/// frame intervals.
/// \retval core::ErrorCode::Unsupported The lattice is 2-D (shots move
///         along a line or arc of cameras).
core::Result<ShotContext> shotContext(const core::TakeReader &take, const core::Lattice &lattice);

/// \brief A speed keyframe of a ramp: at output time \p at the speed is
/// \p percent; between keys it changes linearly, before the first and
/// after the last it stays.
struct SpeedKey {
	double at = 0; ///< Output seconds from the shot's start, >= 0.
	double percent = 100; ///< >= 0.
};

/// \brief The path start + scale * integral over [0, u] of speed / 100,
/// exactly: keys at 0, at each speed key inside (0, \p end) and at \p end,
/// each segment Easing::Quadratic (a linearly changing speed integrates to
/// a quadratic). Speeds must be >= 0 and keys sorted (timeRamp() checks).
Path integrateSpeed(const std::vector<SpeedKey> &speed, double end, double start = 0,
                    double scale = 1);

/// \brief Frozen moment (bullet time): time stands still while the view
/// sweeps from one camera to another.
struct FrozenMomentOptions {
	std::optional<double> time; ///< Scene time; default the middle of the span.
	std::string from; ///< Camera id the sweep starts at; default the first.
	std::string to; ///< Camera id it ends at; default the last.
	double duration = 3; ///< Output seconds of the sweep, > 0.
	double fps = 0; ///< Output frames per second; 0: the recording's rate.
	Easing easing = Easing::EaseInOut; ///< Of the sweep.
	std::string name; ///< Shot name; default the preset's.
};
/// \brief A frozen-moment shot ("frozen_moment").
/// \retval core::ErrorCode::InvalidArgument An option outside the lattice
///         or out of range; the message names it and gives the range.
core::Result<Shot> frozenMoment(const ShotContext &context,
                                const FrozenMomentOptions &options = {});

/// \brief Live action: the view sweeps while time runs slowly.
struct LiveActionOptions {
	std::string from; ///< Default the first camera.
	std::string to; ///< Default the last camera.
	double duration = 4; ///< Output seconds, > 0.
	double speed = 0.25; ///< Scene seconds per output second, > 0.
	/// Scene time of the first frame; default such that the scene time
	/// covered is centred in the span.
	std::optional<double> start;
	double fps = 0; ///< 0: the recording's rate.
	Easing easing = Easing::EaseInOut; ///< Of the sweep.
	std::string name;
};
/// \brief A live-action shot ("live_action").
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> liveAction(const ShotContext &context, const LiveActionOptions &options = {});

/// \brief Stop-start: time runs at one camera, stops while the view moves
/// to another, then runs on there.
struct StopStartOptions {
	std::string from; ///< Default the first camera.
	std::string to; ///< Default the last camera.
	std::optional<double> stopAt; ///< Scene time it stops at; default the middle.
	double runBefore = 1; ///< Output seconds of running before the stop, >= 0.
	double move = 2; ///< Output seconds of the move while time stands, > 0.
	double runAfter = 1; ///< Output seconds of running after it, >= 0.
	double speed = 1; ///< Scene seconds per output second while running, > 0.
	double fps = 0; ///< 0: the recording's rate.
	Easing easing = Easing::EaseInOut; ///< Of the move.
	std::string name;
};
/// \brief A stop-start shot ("stop_start").
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> stopStart(const ShotContext &context, const StopStartOptions &options = {});

/// \brief Slow motion: time runs 1 / factor as fast, at a fixed camera or
/// while the view moves.
struct SlowMotionOptions {
	double factor = 4; ///< 4: a quarter of real speed; > 0 (< 1: faster).
	std::string camera; ///< Default the middle camera.
	std::string to; ///< Camera the view moves to; empty: it stays.
	std::optional<double> start; ///< Scene time of the first frame; default tMin.
	/// Output seconds, > 0; default until the span's end.
	std::optional<double> duration;
	double fps = 0; ///< 0: the recording's rate.
	Easing easing = Easing::Linear; ///< Of the move, if any.
	std::string name;
};
/// \brief A slow-motion shot ("slow_motion").
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> slowMotion(const ShotContext &context, const SlowMotionOptions &options = {});

/// \brief Time ramp: the speed of time follows keyframes (percent of real
/// time) at a fixed camera; the scene time is their integral.
struct TimeRampOptions {
	/// Speed keys, sorted, at least one; default 100 % -> 10 % -> 100 %.
	std::vector<SpeedKey> speed = { { 0, 100 }, { 1, 10 }, { 2, 100 } };
	/// Output seconds, > 0; default the last key's time (the last speed
	/// holds after it).
	std::optional<double> duration;
	std::string camera; ///< Default the middle camera.
	std::optional<double> start; ///< Scene time of the first frame; default tMin.
	/// Output frame intervals of a time blur (Exposure TimeBlur, so fast
	/// parts blur more), >= 0; 0: plain frames.
	double shutter = 0;
	int samples = 16; ///< Time-blur samples per frame when shutter > 0.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A time-ramp shot ("time_ramp"). Where the integral reaches tMax
/// before the duration ends, the shot ends there (the time path is cut
/// exactly at tMax, and frames after it are left out).
/// \retval core::ErrorCode::InvalidArgument As frozenMoment(), or speed
///         keys unsorted, negative or not finite.
core::Result<Shot> timeRamp(const ShotContext &context, const TimeRampOptions &options = {});

/// \brief Space ramp: the view sweeps with a speed that follows keyframes.
struct SpaceRampOptions {
	std::string from; ///< Default the first camera.
	std::string to; ///< Default the last camera.
	/// Relative speed keys (only their ratios matter: the sweep is scaled
	/// to end at \p to), sorted, >= 0, not all 0; default fast, slow, fast.
	std::vector<SpeedKey> speed = { { 0, 100 }, { 1.5, 10 }, { 3, 100 } };
	std::optional<double> duration; ///< Output seconds, > 0; default the last key's time.
	/// Scene time of the first frame; default the middle of the span (time
	/// frozen), or such that the time run is centred in it.
	std::optional<double> time;
	double timeSpeed = 0; ///< Scene seconds per output second, >= 0; 0: time frozen.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A space-ramp shot ("space_ramp").
/// \retval core::ErrorCode::InvalidArgument As timeRamp().
core::Result<Shot> spaceRamp(const ShotContext &context, const SpaceRampOptions &options = {});

/// \brief Time blur: time runs and each frame integrates a shutter window
/// of it (Exposure TimeBlur, or SpaceTimeBlur when blurCamera).
struct TimeBlurOptions {
	std::string camera; ///< Default the middle camera.
	std::string to; ///< Camera the view moves to; empty: it stays.
	bool blurCamera = false; ///< The shutter also blurs the view's move.
	double speed = 1; ///< Scene seconds per output second, > 0.
	double shutter = 1; ///< Output frame intervals, > 0.
	int samples = 16; ///< Per frame, 1 to Exposure::kMaxSamples.
	WindowAlign align = WindowAlign::Centred;
	std::optional<double> start; ///< Scene time of the first frame; default tMin.
	std::optional<double> duration; ///< Output seconds, > 0; default until tMax.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A time-blur shot ("time_blur"). The shutter window of the first
/// and last frames is cut at the shot's ends (see Shot::frameSamples()).
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> timeBlur(const ShotContext &context, const TimeBlurOptions &options = {});

/// \brief Space blur: a frozen-moment sweep whose frames integrate a
/// window of viewpoints.
struct SpaceBlurOptions {
	std::optional<double> time; ///< Scene time; default the middle of the span.
	std::string from; ///< Default the first camera.
	std::string to; ///< Default the last camera.
	double duration = 3; ///< Output seconds of the sweep, > 0.
	/// Rig units of s each frame integrates, >= 0; 0: the shutter window
	/// along the camera path instead. A window past the first or last
	/// camera is cut there.
	double span = 0;
	double shutter = 1; ///< Output frame intervals, > 0 (when span is 0).
	int samples = 16; ///< Per frame, 1 to Exposure::kMaxSamples.
	WindowAlign align = WindowAlign::Centred;
	Easing easing = Easing::EaseInOut; ///< Of the sweep.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A space-blur shot ("space_blur").
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> spaceBlur(const ShotContext &context, const SpaceBlurOptions &options = {});

/// \brief Long exposure: each frame integrates a window of scene time.
struct LongExposureOptions {
	std::string camera; ///< Default the middle camera.
	std::string to; ///< Camera the view moves to; empty: it stays.
	double window = 0.5; ///< Scene seconds per frame, > 0 and <= the span.
	int samples = 128; ///< Per frame, 1 to Exposure::kMaxSamples.
	WindowAlign align = WindowAlign::Before; ///< Before: a trail behind the instant.
	double speed = 1; ///< Scene seconds per output second, >= 0 (0: one still frame).
	/// Scene time of the first frame; default the earliest whose whole
	/// window is inside the span.
	std::optional<double> start;
	/// Output seconds, >= 0; default until the window reaches tMax.
	std::optional<double> duration;
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A long-exposure shot ("long_exposure"); every frame's window
/// lies whole inside the span.
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> longExposure(const ShotContext &context,
                                const LongExposureOptions &options = {});

/// \brief Multiple exposure: each frame composites a few instants, the
/// frame's own and earlier ones.
struct MultipleExposureOptions {
	std::string camera; ///< Default the middle camera.
	std::string to; ///< Camera the view moves to; empty: it stays.
	int count = 4; ///< Instants per frame, 1 to Exposure::kMaxSamples.
	double spacing = 0.1; ///< Scene seconds between instants, > 0.
	/// Weight of each instant against the next later one, > 0: 1 equal
	/// weights, 0.5 each earlier instant half as strong.
	double decay = 1;
	double speed = 1; ///< Scene seconds per output second, >= 0 (0: one still frame).
	/// Scene time of the first frame; default the earliest whose earliest
	/// instant is inside the span.
	std::optional<double> start;
	std::optional<double> duration; ///< Output seconds, >= 0; default until tMax.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A multiple-exposure shot ("multiple_exposure"): instants at
/// offsets 0, -spacing, ..., -(count - 1) spacing from each frame's t, with
/// weights proportional to 1, decay, decay^2, ... (normalised), all inside
/// the span.
/// \retval core::ErrorCode::InvalidArgument As frozenMoment().
core::Result<Shot> multipleExposure(const ShotContext &context,
                                    const MultipleExposureOptions &options = {});

/// \brief Motion compensation: a fixed camera with time running, and a
/// region of the output whose own motion the renderer removes.
struct MotionCompensationOptions {
	MotionRegion region; ///< Must lie inside the output.
	std::string camera; ///< Default the middle camera.
	double speed = 1; ///< Scene seconds per output second, > 0.
	std::optional<double> start; ///< Scene time of the first frame; default tMin.
	std::optional<double> duration; ///< Output seconds, > 0; default until tMax.
	double fps = 0; ///< 0: the recording's rate.
	std::string name;
};
/// \brief A motion-compensation shot ("motion_compensation"; data only).
/// \retval core::ErrorCode::InvalidArgument As frozenMoment(), or a region
///         outside the output.
core::Result<Shot> motionCompensation(const ShotContext &context,
                                      const MotionCompensationOptions &options);

/// \brief Restoration of one damaged frame.
struct RestorationOptions {
	std::string camera; ///< Camera id; default the middle camera.
	int frame = 0; ///< Index in the camera's frames (ContextCamera::times).
	std::string mask; ///< Mask image path (Restoration::mask), required.
	double fps = 0; ///< Of the one-frame shot; 0: the recording's rate.
	std::string name;
};
/// \brief A restoration shot ("restoration"): one output frame at the
/// camera's frame, at the recording's rate, Shot::restoration set.
/// \retval core::ErrorCode::InvalidArgument No mask, a frame index outside
///         the camera's frames, a camera without frame times, or a frame
///         outside the common span.
core::Result<Shot> restoration(const ShotContext &context, const RestorationOptions &options);

/// \brief Frame-rate conversion: one camera's frames at another rate, at
/// real speed.
struct FrameRateConversionOptions {
	std::string camera; ///< Default the middle camera.
	double fps = 50; ///< Output frames per second, > 0.
	/// The camera's nominal rate, > 0; 0: ContextCamera::rate, or where
	/// that is unknown 1 / its median frame interval rounded to 0.001 fps.
	double sourceFps = 0;
	std::string name;
};
/// \brief A frame-rate conversion shot ("frame_rate_conversion"). The time
/// path goes through the camera's recorded frames inside the span, frame k
/// (counted from the first inside) at output time k / sourceFps, linearly
/// between them: where an output frame's time is a recorded frame's
/// (every second frame for 25 -> 50 fps), t is exactly that frame's time,
/// whatever the timestamps' jitter. s stays at the camera.
/// \retval core::ErrorCode::InvalidArgument As frozenMoment(), a camera
///         without frame times, or fewer than two of its frames in the span.
core::Result<Shot> frameRateConversion(const ShotContext &context,
                                       const FrameRateConversionOptions &options = {});

} // namespace timeslice::effects
