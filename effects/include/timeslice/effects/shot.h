// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The shot format: a path through a take's camera/time lattice and how each
// output frame's exposure samples it.
//
// A shot runs for `frames` output frames at `fps`; frame n lies at output
// time u = n / fps seconds from the shot's start. Two keyframed paths map
// output time to the lattice: `camera` gives s (the rig coordinate of
// LatticeCamera::s: position index or angle, as the rig gives it) and `time`
// gives t (seconds on the take's common clock). The exposure says which
// (s, t) samples make up one frame and with which weights: one sample
// (plain), a shutter window of output time mapped through the paths (time
// blur, space blur along the camera path, space-time blur), a window of
// rig coordinate (space blur) or of scene time (long exposure), or a list of
// instants (multiple exposure). The renderer renders each sample's virtual
// view (Lattice::locate(s, t)) and adds the views with the sample weights.
//
// Every key of both paths lies inside `limits` (the lattice span the shot
// was made for) and every easing stays between its segment's two values, so
// both paths stay inside the limits at every output time; windows that
// reach past the limits or past the shot's ends are cut there (see
// Shot::frameSamples()).
//
// On disk a shot is JSON ("format": "timeslice-shot", "version": 1),
// written atomically; doubles are printed with the shortest text that reads
// back to the same value, so a save and load round trip is exact.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "timeslice/core/result.h"

namespace timeslice::effects {

/// \brief How a path's value moves from one keyframe to the next; u in
/// [0, 1] is the fraction of the segment's output time, e(u) the fraction of
/// the value change. Every easing is monotone with e(0) = 0 and e(1) = 1, so
/// a segment never leaves the range of its two values.
enum class Easing {
	Linear, ///< e(u) = u.
	EaseInOut, ///< Smoothstep: e(u) = 3u^2 - 2u^3 (zero rate at both ends).
	EaseIn, ///< e(u) = u^2 (starts at rest, arrives at twice the mean rate).
	EaseOut, ///< e(u) = u(2 - u) (leaves at twice the mean rate, arrives at rest).
	/// The value stays until the next keyframe, then jumps to that
	/// keyframe's value: e(u) = 0 for u < 1.
	Hold,
	/// e(u) = slope u + (1 - slope) u^2 with Keyframe::slope in [0, 2]: the
	/// rate changes linearly from slope times the segment's mean rate to
	/// (2 - slope) times it. It is the exact integral of a speed that
	/// changes linearly across the segment (time and space ramps); slope 1
	/// is Linear, 0 is EaseIn and 2 is EaseOut.
	Quadratic,
};

/// \brief The name used in shot files: "linear", "ease_in_out", "ease_in",
/// "ease_out", "hold", "quadratic".
std::string_view easingName(Easing easing);

/// \brief Parses a name of easingName().
/// \retval core::ErrorCode::InvalidArgument Unknown name; the message lists the known ones.
core::Result<Easing> parseEasing(std::string_view name);

/// \brief The easing curve e(u) of \p easing at \p u (clamped to [0, 1]);
/// \p slope is used by Easing::Quadratic only.
double ease(Easing easing, double u, double slope = 1);

/// \brief A keyframe of a path.
struct Keyframe {
	double at = 0; ///< Output time, seconds from the shot's start.
	double value = 0; ///< The path's value at \p at (rig units or seconds).
	/// Easing of the segment that starts here (unused on the last key).
	Easing easing = Easing::Linear;
	/// Easing::Quadratic only: the rate at the segment's start as a
	/// multiple of its mean rate, in [0, 2].
	double slope = 1;

	friend bool operator==(const Keyframe &, const Keyframe &) = default;
};

/// \brief A value over output time, keyframed. Before the first key the
/// value is the first key's; after the last, the last key's.
struct Path {
	std::vector<Keyframe> keys; ///< At least one; strictly increasing \p at.

	/// \brief A path that holds \p value at all times.
	static Path constant(double value);

	/// \brief The value at output time \p at (seconds). At a key's time it
	/// is exactly that key's value; inside a segment it lies between the
	/// segment's two values. NaN for an empty path or a NaN \p at.
	double valueAt(double at) const;

	/// \brief The smallest and largest key values (the path's range, as
	/// no easing overshoots); {NaN, NaN} for an empty path.
	std::pair<double, double> range() const;

	/// \brief Checks the keys: at least one, finite times strictly
	/// increasing, finite values, Quadratic slopes in [0, 2].
	/// \param[in] field The path's name for messages ("camera", "time").
	/// \retval core::ErrorCode::InvalidArgument Otherwise; the message names
	///         the field and the key by index.
	core::Result<void> validate(std::string_view field) const;

	friend bool operator==(const Path &, const Path &) = default;
};

/// \brief Which part of a window lies on which side of its frame's instant.
enum class WindowAlign {
	Centred, ///< The window is centred on the frame's instant.
	Before, ///< The window ends at the frame's instant (a trail behind it).
	After, ///< The window starts at the frame's instant (a camera's shutter).
};

/// \brief The name used in shot files: "centred", "before", "after".
std::string_view windowAlignName(WindowAlign align);

/// \brief Parses a name of windowAlignName().
/// \retval core::ErrorCode::InvalidArgument Unknown name; the message lists the known ones.
core::Result<WindowAlign> parseWindowAlign(std::string_view name);

/// \brief How an output frame's image is made from (s, t) samples.
enum class ExposureKind {
	Plain, ///< One sample at the paths' (s, t).
	/// Exposure::samples instants over a shutter window of output time
	/// (Exposure::shutter frame intervals) mapped through the time path; s
	/// stays at the frame's. A fast time ramp therefore blurs more.
	TimeBlur,
	/// Exposure::samples values of s over a window of Exposure::span rig
	/// units, or, when span is 0, over a shutter window of output time
	/// mapped through the camera path; t stays at the frame's.
	SpaceBlur,
	/// As TimeBlur with both paths following the shutter: the motion blur
	/// of a moving virtual camera in a moving scene.
	SpaceTimeBlur,
	/// Exposure::samples instants over a window of Exposure::window seconds
	/// of scene time; s stays at the frame's.
	LongExposure,
	/// The listed instants (Exposure::instants), weighted and composited;
	/// s stays at the frame's.
	MultipleExposure,
};

/// \brief The name used in shot files: "plain", "time_blur", "space_blur",
/// "space_time_blur", "long_exposure", "multiple_exposure".
std::string_view exposureKindName(ExposureKind kind);

/// \brief Parses a name of exposureKindName().
/// \retval core::ErrorCode::InvalidArgument Unknown name; the message lists the known ones.
core::Result<ExposureKind> parseExposureKind(std::string_view name);

/// \brief One instant of a multiple exposure.
struct ExposureInstant {
	/// Scene time, seconds: an offset from the frame's t, or a time on the
	/// take's common clock when Exposure::instantsAbsolute.
	double t = 0;
	double weight = 1; ///< Relative weight, > 0 (normalised over the instants).

	friend bool operator==(const ExposureInstant &, const ExposureInstant &) = default;
};

/// \brief The exposure of every frame of a shot. Only the fields of the
/// kind are used; the others keep their values (and are saved) unused.
struct Exposure {
	/// Most samples one frame may have (validate()).
	static constexpr int kMaxSamples = 4096;

	ExposureKind kind = ExposureKind::Plain;
	/// Samples per frame of the windowed kinds (TimeBlur, SpaceBlur,
	/// SpaceTimeBlur, LongExposure), 1 to kMaxSamples. They lie at the
	/// midpoints of equal parts of the window and weigh the same.
	int samples = 1;
	/// Shutter of TimeBlur, SpaceTimeBlur and SpaceBlur without a span, in
	/// output frame intervals (0.5: half the interval, 1: all of it), > 0.
	double shutter = 1;
	/// SpaceBlur: width of the window of s, rig units, >= 0 (0: the
	/// shutter window along the camera path instead).
	double span = 0;
	/// LongExposure: length of the window of scene time, seconds, > 0.
	double window = 0;
	/// Where every window lies against its frame's instant.
	WindowAlign align = WindowAlign::Centred;
	/// MultipleExposure: the instants, at least one.
	std::vector<ExposureInstant> instants;
	/// MultipleExposure: the instants' t are times on the common clock
	/// (every frame shows the same instants) instead of offsets from the
	/// frame's t.
	bool instantsAbsolute = false;

	/// \brief Checks the fields the kind uses.
	/// \retval core::ErrorCode::InvalidArgument A field out of range; the
	///         message names it ("exposure.samples", ...).
	core::Result<void> validate() const;

	friend bool operator==(const Exposure &, const Exposure &) = default;
};

/// \brief A region of the output whose own motion the renderer removes
/// (the seed paper's local motion compensation: the region stays where it
/// is on the image plane while the rest moves). Data only: the renderer
/// estimates the region's motion and subtracts it from the fields.
struct MotionRegion {
	int x = 0; ///< Left column, output pixels.
	int y = 0; ///< Top row, output pixels.
	int width = 0; ///< Output pixels, > 0.
	int height = 0; ///< Output pixels, > 0.
	/// Output time (seconds) at which the region's content is where the
	/// rectangle says; at other times it is kept there.
	double anchorAt = 0;

	friend bool operator==(const MotionRegion &, const MotionRegion &) = default;
};

/// \brief Restoration of one recorded frame: the pixels a mask marks as
/// damaged are filled from the camera's neighbouring frames. Data only.
struct Restoration {
	std::string camera; ///< Camera id.
	int frame = 0; ///< Index in the camera's frames (LatticeCamera::frames).
	/// Mask image: non-zero pixels are damaged. A relative path is relative
	/// to the folder of the shot file.
	std::string mask;

	friend bool operator==(const Restoration &, const Restoration &) = default;
};

/// \brief The take a shot was made for.
struct TakeRef {
	std::string path; ///< The take folder as the user gave it.
	std::string name; ///< TakeManifest::name.
	/// TakeManifest::startTimeUtc: tells a shot made for another take with
	/// the same folder name.
	std::string startTimeUtc;

	friend bool operator==(const TakeRef &, const TakeRef &) = default;
};

/// \brief The lattice span a shot was made for: every sample lies inside.
struct ShotLimits {
	double sMin = 0; ///< The smallest rig coordinate of the cameras.
	double sMax = 0; ///< The largest rig coordinate of the cameras.
	double tMin = 0; ///< Start of the cameras' common time span, seconds.
	double tMax = 0; ///< End of the cameras' common time span, seconds.

	friend bool operator==(const ShotLimits &, const ShotLimits &) = default;
};

/// \brief One weighted sample of an output frame: the virtual view at rig
/// coordinate \p s and scene time \p t.
struct Sample {
	double s = 0;
	double t = 0;
	double weight = 0; ///< > 0; a frame's weights sum to 1.

	friend bool operator==(const Sample &, const Sample &) = default;
};

/// \brief A shot: what to render from a take, frame by frame.
struct Shot {
	static constexpr int kVersion = 1; ///< The version this build writes and reads.

	int version = kVersion;
	std::string name;
	std::string preset; ///< The preset that wrote it ("frozen_moment", ...; empty if none).
	TakeRef take;
	static constexpr int kMaxSide = 16384; ///< Largest width and height validate() accepts.
	int width = 0; ///< Output size, pixels, 1..kMaxSide.
	int height = 0;
	double fps = 25; ///< Output frames per second.
	int frames = 1; ///< Output frames; frame n lies at output time n / fps.
	ShotLimits limits;
	Path camera; ///< s over output time.
	Path time; ///< t over output time.
	Exposure exposure;
	std::optional<MotionRegion> motionCompensation;
	std::optional<Restoration> restoration;
	std::map<std::string, std::string> notes; ///< Free text kept with the shot.

	/// \brief Output time of frame \p frame, seconds: frame / fps.
	double outputTime(int frame) const { return frame / fps; }
	/// \brief s at frame \p frame (the camera path at outputTime()).
	double sAt(int frame) const { return camera.valueAt(outputTime(frame)); }
	/// \brief t at frame \p frame (the time path at outputTime()).
	double tAt(int frame) const { return time.valueAt(outputTime(frame)); }

	/// \brief The samples of frame \p frame (0 to frames - 1), with weights
	/// summing to 1; deterministic (no randomness).
	///
	/// Windows are cut, not shifted: a shutter window (in output time) to
	/// the shot's output span [0, (frames - 1) / fps], a window of s to
	/// [sMin, sMax], a window of scene time to [tMin, tMax]; the samples
	/// spread over what remains, so the first and last frames blur one-sided
	/// rather than stacking samples on a held end value. Multiple exposure
	/// instants outside [tMin, tMax] are clamped to it (the presets keep
	/// them inside). Every sample then lies inside the limits.
	/// \context Requires a shot that passes validate().
	std::vector<Sample> frameSamples(int frame) const;

	/// \brief Checks the shot: version, sizes, fps > 0, frames > 0, finite
	/// limits with min <= max, both paths valid with every key inside the
	/// limits, the exposure, the motion region inside the output, the
	/// restoration's fields.
	/// \retval core::ErrorCode::InvalidArgument Otherwise; the message names
	///         the field.
	core::Result<void> validate() const;

	friend bool operator==(const Shot &, const Shot &) = default;
};

/// \brief The shot as JSON text (pretty-printed, doubles exact).
std::string shotToJson(const Shot &shot);

/// \brief Parses shot JSON; \p source names the file in errors.
/// \retval core::ErrorCode::InvalidData Not JSON, not a shot, a missing
///         field, a field of the wrong type or out of range (the message
///         names \p source and the field), or a version newer than
///         Shot::kVersion ("written by a newer Timeslice (version N; this
///         build reads 1)").
core::Result<Shot> shotFromJson(const std::string &text, const std::string &source);

/// \brief Reads the shot file \p path.
/// \retval core::ErrorCode::NotFound \p path does not exist.
/// \retval core::ErrorCode::IoError It cannot be read.
/// \retval core::ErrorCode::InvalidData As shotFromJson().
core::Result<Shot> loadShot(const std::filesystem::path &path);

/// \brief Writes \p shot to \p path atomically (a temporary file in the
/// same folder, flushed, then renamed over \p path).
/// \retval core::ErrorCode::InvalidArgument The shot fails validate().
/// \retval core::ErrorCode::IoError The folder does not exist or writing
///         failed; nothing is left behind and an existing file is unchanged.
core::Result<void> saveShot(const std::filesystem::path &path, const Shot &shot);

} // namespace timeslice::effects
