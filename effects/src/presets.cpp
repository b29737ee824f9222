// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/presets.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <set>
#include <system_error>
#include <tuple>
#include <utility>

namespace timeslice::effects {

namespace {

using core::ErrorCode;
using core::makeError;
using core::Result;

/// Most frames a preset writes (about 46 hours at 60 fps).
constexpr double kMaxFrames = 1e7;
/// Slack, in seconds or rig units, for a computed end that should equal a
/// limit: rounding in start + duration * speed must not refuse it.
constexpr double kSlack = 1e-9;

std::string num(double v)
{
	std::array<char, 32> buf {};
	const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
	return ec == std::errc {} ? std::string(buf.data(), end) : std::string("?");
}

std::unexpected<core::Error> invalid(std::string_view preset, const std::string &message)
{
	return makeError(ErrorCode::InvalidArgument, std::string(preset) + ": " + message);
}

std::string spanText(double lo, double hi, const char *unit)
{
	// Appended piece by piece: GCC 12 reports a false -Wrestrict for "[" + string.
	std::string text(1, '[');
	text += num(lo);
	text += ", ";
	text += num(hi);
	text += ']';
	text += unit;
	return text;
}

double median(std::vector<double> v)
{
	if (v.empty())
		return 0;
	std::sort(v.begin(), v.end());
	const std::size_t n = v.size();
	return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double medianInterval(const std::vector<double> &times)
{
	std::vector<double> d;
	for (std::size_t i = 1; i < times.size(); ++i)
		d.push_back(times[i] - times[i - 1]);
	return median(std::move(d));
}

/// The camera \p id, or \p fallback (an index into the cameras) when empty.
Result<const ContextCamera *> findCamera(const ShotContext &c, std::string_view preset,
                                         const std::string &id, std::size_t fallback,
                                         const char *option)
{
	if (id.empty())
		return &c.cameras[fallback];
	std::string ids;
	for (const auto &cam : c.cameras) {
		if (cam.id == id)
			return &cam;
		ids += (ids.empty() ? "" : ", ") + cam.id;
	}
	return invalid(preset, std::string(option) + " = '" + id +
	                               "' is not a camera of the lattice (cameras: " + ids + ")");
}

std::size_t first(const ShotContext &)
{
	return 0;
}
std::size_t last(const ShotContext &c)
{
	return c.cameras.size() - 1;
}
std::size_t middle(const ShotContext &c)
{
	return (c.cameras.size() - 1) / 2;
}

/// \p fps, or for 0 the recording's rate: the cameras' median nominal
/// rate, else 1 / frameInterval rounded to 0.001 fps (a measured interval
/// is never exactly 1 / 25 s).
Result<double> outputFps(const ShotContext &c, std::string_view preset, double fps)
{
	if (fps == 0) {
		std::vector<double> rates;
		for (const auto &cam : c.cameras)
			if (cam.rate > 0 && std::isfinite(cam.rate))
				rates.push_back(cam.rate);
		if (!rates.empty())
			return median(std::move(rates));
		if (!(c.frameInterval > 0))
			return invalid(preset,
			               "fps = 0 asks for the recording's rate, but the take's "
			               "cameras hold one frame each and have no nominal rate: "
			               "give fps");
		return std::round(1000 / c.frameInterval) / 1000;
	}
	if (!std::isfinite(fps) || fps < 0)
		return invalid(preset,
		               "fps = " + num(fps) + " must be > 0 (or 0: the recording's rate)");
	return fps;
}

/// Frames of a shot lasting \p duration output seconds: frame n at n / fps
/// for every n / fps <= duration.
Result<int> frameCount(std::string_view preset, double duration, double fps)
{
	const double n = std::floor(duration * fps + 1e-6) + 1;
	if (!(n <= kMaxFrames))
		return invalid(preset, "duration " + num(duration) + " s at " + num(fps) +
		                               " fps is too many frames (at most " +
		                               num(kMaxFrames) + ")");
	return static_cast<int>(n);
}

Result<void> positive(std::string_view preset, const char *option, double v)
{
	if (!std::isfinite(v) || !(v > 0))
		return invalid(preset, std::string(option) + " = " + num(v) + " must be > 0");
	return {};
}

Result<void> nonNegative(std::string_view preset, const char *option, double v)
{
	if (!std::isfinite(v) || !(v >= 0))
		return invalid(preset, std::string(option) + " = " + num(v) + " must be >= 0");
	return {};
}

Result<void> samplesInRange(std::string_view preset, const char *option, int n)
{
	if (n < 1 || n > Exposure::kMaxSamples)
		return invalid(preset, std::string(option) + " = " + std::to_string(n) +
		                               " must be in [1, " +
		                               std::to_string(Exposure::kMaxSamples) + "]");
	return {};
}

/// Checks that \p t (an option) lies in [lo, hi] of scene time.
Result<void> timeInside(std::string_view preset, const std::string &option, double t, double lo,
                        double hi, const char *what = "the take's common time span")
{
	if (!std::isfinite(t) || t < lo || t > hi)
		return invalid(preset, option + " = " + num(t) + " s is outside " + what + " " +
		                               spanText(lo, hi, " s"));
	return {};
}

/// A shot with the context's take, size and limits.
Shot baseShot(const ShotContext &c, std::string_view preset, const std::string &name, double fps,
              int frames)
{
	Shot shot;
	shot.name = name.empty() ? std::string(preset) : name;
	shot.preset = std::string(preset);
	shot.take = c.take;
	shot.width = c.width;
	shot.height = c.height;
	shot.fps = fps;
	shot.frames = frames;
	shot.limits = c.limits();
	return shot;
}

/// Clamps rounding out of the keys (an end computed as start + duration *
/// speed may miss a limit by an ulp), then checks the shot.
Result<Shot> finish(Shot shot, std::string_view preset)
{
	for (auto &k : shot.camera.keys)
		k.value = std::clamp(k.value, shot.limits.sMin, shot.limits.sMax);
	for (auto &k : shot.time.keys)
		k.value = std::clamp(k.value, shot.limits.tMin, shot.limits.tMax);
	if (auto ok = shot.validate(); !ok)
		return invalid(preset, ok.error().message);
	return shot;
}

/// From \p a at 0 to \p b at \p duration (constant when they are equal or
/// the duration is 0).
Path sweep(double a, double b, double duration, Easing easing)
{
	if (a == b || !(duration > 0))
		return Path::constant(a);
	return Path { { Keyframe { 0, a, easing, 1 },
		        Keyframe { duration, b, Easing::Linear, 1 } } };
}

/// Scene time running at \p speed from \p start for \p duration output
/// seconds, with \p end its value at the end.
Path run(double start, double end, double duration)
{
	return sweep(start, end, duration, Easing::Linear);
}

/// The earliest instant t with t - \p before >= \p lo in floating point,
/// so that a window computed as t - before never reaches past \p lo.
double earliest(double lo, double before)
{
	double t = lo + before;
	while (t - before < lo)
		t = std::nextafter(t, HUGE_VAL);
	return t;
}

/// The latest instant t with t + \p after <= \p hi in floating point.
double latest(double hi, double after)
{
	double t = hi - after;
	while (t + after > hi)
		t = std::nextafter(t, -HUGE_VAL);
	return t;
}

/// The time of a preset whose time runs at a constant speed inside
/// [lo, hi] (the span less the room its exposure needs).
struct Running {
	double start = 0;
	double end = 0; ///< Scene time at the end.
	double duration = 0; ///< Output seconds.
};

Result<Running> running(std::string_view preset, double speed, std::optional<double> start,
                        std::optional<double> duration, double lo, double hi, bool allowStill,
                        const char *room)
{
	if (allowStill) {
		if (auto ok = nonNegative(preset, "speed", speed); !ok)
			return std::unexpected(ok.error());
	} else if (auto ok = positive(preset, "speed", speed); !ok) {
		return std::unexpected(ok.error());
	}
	Running r;
	r.start = start.value_or(lo);
	if (auto ok = timeInside(preset, "start", r.start, lo, hi, room); !ok)
		return std::unexpected(ok.error());
	if (duration) {
		r.duration = *duration;
		if (auto ok = allowStill ? nonNegative(preset, "duration", r.duration)
		                         : positive(preset, "duration", r.duration);
		    !ok)
			return std::unexpected(ok.error());
		r.end = r.start + r.duration * speed;
		if (r.end > hi + kSlack)
			return invalid(preset, "start " + num(r.start) + " s + duration " +
			                               num(r.duration) + " s x speed " +
			                               num(speed) + " ends at " + num(r.end) +
			                               " s, past " + room + " " +
			                               spanText(lo, hi, " s"));
		r.end = std::min(r.end, hi);
	} else if (speed > 0) {
		r.end = hi;
		r.duration = (hi - r.start) / speed;
		if (!allowStill && !(r.duration > 0))
			return invalid(preset, "start = " + num(r.start) +
			                               " s leaves no time before " + num(hi) +
			                               " s: give an earlier start");
	} else {
		r.end = r.start; // a still: one frame
	}
	return r;
}

Result<void> checkSpeedKeys(std::string_view preset, const std::vector<SpeedKey> &keys)
{
	if (keys.empty())
		return invalid(preset, "speed has no keys (it needs at least one)");
	for (std::size_t i = 0; i < keys.size(); ++i) {
		const std::string at = "speed[" + std::to_string(i) + "]";
		if (!std::isfinite(keys[i].at) || keys[i].at < 0)
			return invalid(preset, at + ".at = " + num(keys[i].at) + " must be >= 0");
		if (!std::isfinite(keys[i].percent) || keys[i].percent < 0)
			return invalid(preset,
			               at + ".percent = " + num(keys[i].percent) + " must be >= 0");
		if (i > 0 && !(keys[i].at > keys[i - 1].at))
			return invalid(preset, at + ".at = " + num(keys[i].at) +
			                               " must be later than speed[" +
			                               std::to_string(i - 1) + "].at");
	}
	return {};
}

double speedAt(const std::vector<SpeedKey> &keys, double u)
{
	if (u <= keys.front().at)
		return keys.front().percent;
	if (u >= keys.back().at)
		return keys.back().percent;
	const auto next = std::upper_bound(keys.begin(), keys.end(), u,
	                                   [](double a, const SpeedKey &k) { return a < k.at; });
	const SpeedKey &a = *(next - 1);
	const SpeedKey &b = *next;
	return a.percent + (u - a.at) / (b.at - a.at) * (b.percent - a.percent);
}

/// Cuts the non-decreasing \p path where it reaches \p limit: the segment
/// that crosses it ends there (its Quadratic easing solved for the
/// crossing), later keys are dropped. Returns the output time of the cut.
double cutAt(Path &path, double limit)
{
	auto &keys = path.keys;
	const auto over = std::find_if(keys.begin(), keys.end(),
	                               [&](const Keyframe &k) { return k.value > limit; });
	if (over == keys.end())
		return keys.back().at;
	if (over == keys.begin()) {
		keys = { Keyframe { keys.front().at, limit, Easing::Linear, 1 } };
		return keys.front().at;
	}
	Keyframe &k0 = *(over - 1);
	const Keyframe k1 = *over;
	// e(u) = slope u + (1 - slope) u^2 = r, solved in the form that stays
	// accurate for any slope in [0, 2].
	const double r = (limit - k0.value) / (k1.value - k0.value);
	const double slope = k0.easing == Easing::Quadratic ? k0.slope : 1;
	const double a = 1 - slope;
	const double u =
	        r > 0 ? std::min(1.0, 2 * r / (slope + std::sqrt(slope * slope + 4 * a * r))) : 0;
	const double cut = k0.at + u * (k1.at - k0.at);
	keys.erase(over, keys.end());
	if (u == 0)
		return k0.at;
	// The kept part of the segment: its start rate over its mean rate.
	k0.slope = std::clamp(slope * u / r, 0.0, 2.0);
	k0.easing = Easing::Quadratic;
	keys.push_back(Keyframe { cut, limit, Easing::Linear, 1 });
	return cut;
}

/// A moving or fixed viewpoint over \p duration: \p camera to \p to.
Result<Path> viewpoint(const ShotContext &c, std::string_view preset, const std::string &camera,
                       const std::string &to, double duration, Easing easing)
{
	auto a = findCamera(c, preset, camera, middle(c), "camera");
	if (!a)
		return std::unexpected(a.error());
	if (to.empty())
		return Path::constant((*a)->s);
	auto b = findCamera(c, preset, to, middle(c), "to");
	if (!b)
		return std::unexpected(b.error());
	return sweep((*a)->s, (*b)->s, duration, easing);
}

/// The shot of a preset whose time runs (see running()) at a fixed or
/// moving viewpoint.
Result<Shot> runningShot(const ShotContext &c, std::string_view preset, const std::string &name,
                         double fpsOption, const std::string &camera, const std::string &to,
                         Easing easing, const Running &r)
{
	auto fps = outputFps(c, preset, fpsOption);
	if (!fps)
		return std::unexpected(fps.error());
	auto frames = frameCount(preset, r.duration, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	auto path = viewpoint(c, preset, camera, to, r.duration, easing);
	if (!path)
		return std::unexpected(path.error());
	Shot shot = baseShot(c, preset, name, *fps, *frames);
	shot.camera = std::move(*path);
	shot.time = run(r.start, r.end, r.duration);
	return shot;
}

/// The frozen-moment sweep, under the name \p preset (space blur uses it too).
Result<Shot> frozenShot(const ShotContext &c, std::string_view preset, const FrozenMomentOptions &o)
{
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	const double t = o.time.value_or(0.5 * (c.tMin + c.tMax));
	if (auto ok = timeInside(preset, "time", t, c.tMin, c.tMax); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "duration", o.duration); !ok)
		return std::unexpected(ok.error());
	auto a = findCamera(c, preset, o.from, first(c), "from");
	auto b = findCamera(c, preset, o.to, last(c), "to");
	auto fps = outputFps(c, preset, o.fps);
	if (!a || !b || !fps)
		return std::unexpected(!a ? a.error() : !b ? b.error() : fps.error());
	auto frames = frameCount(preset, o.duration, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, *fps, *frames);
	shot.camera = sweep((*a)->s, (*b)->s, o.duration, o.easing);
	shot.time = Path::constant(t);
	return shot;
}

} // namespace

// ---- Context ---------------------------------------------------------------

ShotLimits ShotContext::limits() const
{
	ShotLimits l { 0, 0, tMin, tMax };
	if (cameras.empty())
		return l;
	const auto [lo, hi] = std::minmax_element(
	        cameras.begin(), cameras.end(),
	        [](const ContextCamera &a, const ContextCamera &b) { return a.s < b.s; });
	l.sMin = lo->s;
	l.sMax = hi->s;
	return l;
}

Result<void> ShotContext::check() const
{
	const auto bad = [](const std::string &m) {
		return makeError(ErrorCode::InvalidArgument, "shot context: " + m);
	};
	if (width <= 0 || height <= 0)
		return bad("size " + std::to_string(width) + " x " + std::to_string(height) +
		           " must be > 0");
	if (cameras.empty())
		return bad("no cameras");
	if (!std::isfinite(tMin) || !std::isfinite(tMax) || tMin > tMax)
		return bad("time span " + spanText(tMin, tMax, " s") +
		           " is not finite or reversed");
	if (!std::isfinite(frameInterval) || frameInterval < 0)
		return bad("frameInterval = " + num(frameInterval) + " must be >= 0");
	std::set<std::string> ids;
	for (const auto &cam : cameras) {
		if (!ids.insert(cam.id).second)
			return bad("two cameras are called '" + cam.id + "'");
		if (!std::isfinite(cam.s))
			return bad("camera '" + cam.id + "' has s = " + num(cam.s));
		for (std::size_t i = 0; i < cam.times.size(); ++i)
			if (!std::isfinite(cam.times[i]) ||
			    (i > 0 && cam.times[i] <= cam.times[i - 1]))
				return bad("camera '" + cam.id + "': frame " + std::to_string(i) +
				           "'s time " + num(cam.times[i]) +
				           " is not finite or not after the previous frame's");
	}
	return {};
}

Result<ShotContext> shotContext(const core::TakeReader &take, const core::Lattice &lattice)
{
	if (lattice.dimensions() != 1)
		return makeError(ErrorCode::Unsupported,
		                 take.dir().string() +
		                         ": shots move along a line or arc of cameras; this "
		                         "take's cameras are placed in a plane (2-D)");
	ShotContext c;
	c.take =
	        TakeRef { take.dir().string(), take.manifest().name, take.manifest().startTimeUtc };
	std::vector<double> intervals;
	for (const auto &cam : lattice.cameras()) {
		c.cameras.push_back(ContextCamera {
		        cam.id, cam.s, take.manifest().cameras.at(cam.takeIndex).rate, cam.times });
		if (cam.times.size() > 1)
			intervals.push_back(medianInterval(cam.times));
	}
	const auto &first = take.manifest().cameras.at(lattice.cameras().front().takeIndex);
	c.width = first.width;
	c.height = first.height;
	std::tie(c.tMin, c.tMax) = lattice.commonTimeRange();
	c.frameInterval = median(std::move(intervals));
	return c;
}

// ---- Ramps -------------------------------------------------------------------

Path integrateSpeed(const std::vector<SpeedKey> &speed, double end, double start, double scale)
{
	if (speed.empty() || !(end > 0))
		return Path::constant(start);
	std::vector<double> at { 0 };
	for (const auto &k : speed)
		if (k.at > 0 && k.at < end)
			at.push_back(k.at);
	at.push_back(end);
	Path path;
	double value = start;
	for (std::size_t i = 0; i + 1 < at.size(); ++i) {
		const double v0 = speedAt(speed, at[i]);
		const double v1 = speedAt(speed, at[i + 1]);
		const double slope = v0 + v1 > 0 ? 2 * v0 / (v0 + v1) : 1;
		path.keys.push_back(Keyframe { at[i], value, Easing::Quadratic, slope });
		value += scale * (at[i + 1] - at[i]) * 0.5 * (v0 + v1) / 100;
	}
	path.keys.push_back(Keyframe { end, value, Easing::Linear, 1 });
	return path;
}

// ---- Presets -----------------------------------------------------------------

Result<Shot> frozenMoment(const ShotContext &c, const FrozenMomentOptions &o)
{
	auto shot = frozenShot(c, "frozen_moment", o);
	if (!shot)
		return shot;
	return finish(std::move(*shot), "frozen_moment");
}

Result<Shot> liveAction(const ShotContext &c, const LiveActionOptions &o)
{
	constexpr std::string_view preset = "live_action";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "duration", o.duration); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "speed", o.speed); !ok)
		return std::unexpected(ok.error());
	const double length = o.duration * o.speed;
	if (length > c.tMax - c.tMin)
		return invalid(preset, "duration " + num(o.duration) + " s x speed " +
		                               num(o.speed) + " covers " + num(length) +
		                               " s of scene time, longer than the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	const double start = o.start.value_or(0.5 * (c.tMin + c.tMax) - 0.5 * length);
	if (auto ok = timeInside(preset, "start", start, c.tMin, c.tMax); !ok)
		return std::unexpected(ok.error());
	if (start + length > c.tMax + kSlack)
		return invalid(preset, "duration " + num(o.duration) + " s x speed " +
		                               num(o.speed) + " from start " + num(start) +
		                               " s ends at " + num(start + length) +
		                               " s, past the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	auto a = findCamera(c, preset, o.from, first(c), "from");
	auto b = findCamera(c, preset, o.to, last(c), "to");
	auto fps = outputFps(c, preset, o.fps);
	if (!a || !b || !fps)
		return std::unexpected(!a ? a.error() : !b ? b.error() : fps.error());
	auto frames = frameCount(preset, o.duration, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, *fps, *frames);
	shot.camera = sweep((*a)->s, (*b)->s, o.duration, o.easing);
	shot.time = run(start, std::min(start + length, c.tMax), o.duration);
	return finish(std::move(shot), preset);
}

Result<Shot> stopStart(const ShotContext &c, const StopStartOptions &o)
{
	constexpr std::string_view preset = "stop_start";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	for (const auto &[option, v] :
	     { std::pair { "runBefore", o.runBefore }, std::pair { "runAfter", o.runAfter } })
		if (auto ok = nonNegative(preset, option, v); !ok)
			return std::unexpected(ok.error());
	if (auto ok = positive(preset, "move", o.move); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "speed", o.speed); !ok)
		return std::unexpected(ok.error());
	const double stop = o.stopAt.value_or(0.5 * (c.tMin + c.tMax));
	const double begin = stop - o.runBefore * o.speed;
	const double end = stop + o.runAfter * o.speed;
	if (auto ok = timeInside(preset, "stopAt", stop, c.tMin, c.tMax); !ok)
		return std::unexpected(ok.error());
	if (begin < c.tMin - kSlack || end > c.tMax + kSlack)
		return invalid(preset,
		               "stopAt " + num(stop) + " s with runBefore " + num(o.runBefore) +
		                       " s and runAfter " + num(o.runAfter) + " s at speed " +
		                       num(o.speed) + " runs over " + spanText(begin, end, " s") +
		                       ", outside the span " + spanText(c.tMin, c.tMax, " s"));
	auto a = findCamera(c, preset, o.from, first(c), "from");
	auto b = findCamera(c, preset, o.to, last(c), "to");
	auto fps = outputFps(c, preset, o.fps);
	if (!a || !b || !fps)
		return std::unexpected(!a ? a.error() : !b ? b.error() : fps.error());
	const double u1 = o.runBefore;
	const double u2 = u1 + o.move;
	const double u3 = u2 + o.runAfter;
	auto frames = frameCount(preset, u3, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, *fps, *frames);
	if (u1 > 0) {
		shot.time.keys.push_back({ 0, begin, Easing::Linear, 1 });
		shot.camera.keys.push_back({ 0, (*a)->s, Easing::Hold, 1 });
	}
	shot.time.keys.push_back({ u1, stop, Easing::Hold, 1 });
	shot.time.keys.push_back({ u2, stop, Easing::Linear, 1 });
	if (u3 > u2)
		shot.time.keys.push_back({ u3, end, Easing::Linear, 1 });
	shot.camera.keys.push_back({ u1, (*a)->s, o.easing, 1 });
	shot.camera.keys.push_back({ u2, (*b)->s, Easing::Linear, 1 });
	return finish(std::move(shot), preset);
}

Result<Shot> slowMotion(const ShotContext &c, const SlowMotionOptions &o)
{
	constexpr std::string_view preset = "slow_motion";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "factor", o.factor); !ok)
		return std::unexpected(ok.error());
	auto r = running(preset, 1 / o.factor, o.start, o.duration, c.tMin, c.tMax, false,
	                 "the take's common time span");
	if (!r)
		return std::unexpected(r.error());
	auto shot = runningShot(c, preset, o.name, o.fps, o.camera, o.to, o.easing, *r);
	if (!shot)
		return shot;
	return finish(std::move(*shot), preset);
}

Result<Shot> timeRamp(const ShotContext &c, const TimeRampOptions &o)
{
	constexpr std::string_view preset = "time_ramp";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = checkSpeedKeys(preset, o.speed); !ok)
		return std::unexpected(ok.error());
	const double duration = o.duration.value_or(o.speed.back().at);
	if (auto ok = positive(preset, "duration", duration); !ok)
		return std::unexpected(ok.error());
	if (auto ok = nonNegative(preset, "shutter", o.shutter); !ok)
		return std::unexpected(ok.error());
	if (o.shutter > 0)
		if (auto ok = samplesInRange(preset, "samples", o.samples); !ok)
			return std::unexpected(ok.error());
	const double start = o.start.value_or(c.tMin);
	if (auto ok = timeInside(preset, "start", start, c.tMin, c.tMax); !ok)
		return std::unexpected(ok.error());
	auto cam = findCamera(c, preset, o.camera, middle(c), "camera");
	auto fps = outputFps(c, preset, o.fps);
	if (!cam || !fps)
		return std::unexpected(!cam ? cam.error() : fps.error());
	Path time = integrateSpeed(o.speed, duration, start);
	// The ramp may run out of recorded time: the shot ends where it does.
	const double end = cutAt(time, c.tMax);
	auto frames = frameCount(preset, end, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, *fps, *frames);
	shot.camera = Path::constant((*cam)->s);
	shot.time = std::move(time);
	if (o.shutter > 0) {
		shot.exposure.kind = ExposureKind::TimeBlur;
		shot.exposure.shutter = o.shutter;
		shot.exposure.samples = o.samples;
	}
	return finish(std::move(shot), preset);
}

Result<Shot> spaceRamp(const ShotContext &c, const SpaceRampOptions &o)
{
	constexpr std::string_view preset = "space_ramp";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = checkSpeedKeys(preset, o.speed); !ok)
		return std::unexpected(ok.error());
	const double duration = o.duration.value_or(o.speed.back().at);
	if (auto ok = positive(preset, "duration", duration); !ok)
		return std::unexpected(ok.error());
	if (auto ok = nonNegative(preset, "timeSpeed", o.timeSpeed); !ok)
		return std::unexpected(ok.error());
	const double length = duration * o.timeSpeed;
	if (length > c.tMax - c.tMin)
		return invalid(preset, "duration " + num(duration) + " s x timeSpeed " +
		                               num(o.timeSpeed) + " covers " + num(length) +
		                               " s of scene time, longer than the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	const double start = o.time.value_or(0.5 * (c.tMin + c.tMax) - 0.5 * length);
	if (auto ok = timeInside(preset, "time", start, c.tMin, c.tMax); !ok)
		return std::unexpected(ok.error());
	if (start + length > c.tMax + kSlack)
		return invalid(preset, "time " + num(start) + " s + duration " + num(duration) +
		                               " s x timeSpeed " + num(o.timeSpeed) +
		                               " runs past the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	auto a = findCamera(c, preset, o.from, first(c), "from");
	auto b = findCamera(c, preset, o.to, last(c), "to");
	auto fps = outputFps(c, preset, o.fps);
	if (!a || !b || !fps)
		return std::unexpected(!a ? a.error() : !b ? b.error() : fps.error());
	const double sA = (*a)->s;
	const double sB = (*b)->s;
	const double total = integrateSpeed(o.speed, duration).keys.back().value;
	if (!(total > 0))
		return invalid(preset, "speed is 0 over the whole duration: the view never moves");
	auto frames = frameCount(preset, duration, *fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, *fps, *frames);
	shot.camera = integrateSpeed(o.speed, duration, sA, (sB - sA) / total);
	// The sweep ends exactly at the camera, whatever the rounding.
	shot.camera.keys.back().value = sB;
	shot.time = run(start, std::min(start + length, c.tMax), duration);
	return finish(std::move(shot), preset);
}

Result<Shot> timeBlur(const ShotContext &c, const TimeBlurOptions &o)
{
	constexpr std::string_view preset = "time_blur";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "shutter", o.shutter); !ok)
		return std::unexpected(ok.error());
	if (auto ok = samplesInRange(preset, "samples", o.samples); !ok)
		return std::unexpected(ok.error());
	auto r = running(preset, o.speed, o.start, o.duration, c.tMin, c.tMax, false,
	                 "the take's common time span");
	if (!r)
		return std::unexpected(r.error());
	auto shot = runningShot(c, preset, o.name, o.fps, o.camera, o.to, Easing::Linear, *r);
	if (!shot)
		return shot;
	shot->exposure.kind = o.blurCamera ? ExposureKind::SpaceTimeBlur : ExposureKind::TimeBlur;
	shot->exposure.shutter = o.shutter;
	shot->exposure.samples = o.samples;
	shot->exposure.align = o.align;
	return finish(std::move(*shot), preset);
}

Result<Shot> spaceBlur(const ShotContext &c, const SpaceBlurOptions &o)
{
	constexpr std::string_view preset = "space_blur";
	if (auto ok = nonNegative(preset, "span", o.span); !ok)
		return std::unexpected(ok.error());
	if (o.span == 0)
		if (auto ok = positive(preset, "shutter", o.shutter); !ok)
			return std::unexpected(ok.error());
	if (auto ok = samplesInRange(preset, "samples", o.samples); !ok)
		return std::unexpected(ok.error());
	auto shot = frozenShot(
	        c, preset,
	        FrozenMomentOptions { o.time, o.from, o.to, o.duration, o.fps, o.easing, o.name });
	if (!shot)
		return shot;
	shot->exposure.kind = ExposureKind::SpaceBlur;
	shot->exposure.span = o.span;
	shot->exposure.shutter = o.shutter;
	shot->exposure.samples = o.samples;
	shot->exposure.align = o.align;
	return finish(std::move(*shot), preset);
}

Result<Shot> longExposure(const ShotContext &c, const LongExposureOptions &o)
{
	constexpr std::string_view preset = "long_exposure";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "window", o.window); !ok)
		return std::unexpected(ok.error());
	if (o.window > c.tMax - c.tMin)
		return invalid(preset, "window = " + num(o.window) + " s is longer than the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	if (auto ok = samplesInRange(preset, "samples", o.samples); !ok)
		return std::unexpected(ok.error());
	// The frame's instant may range where its whole window stays inside.
	const double before = o.align == WindowAlign::Before    ? o.window
	                      : o.align == WindowAlign::Centred ? 0.5 * o.window
	                                                        : 0;
	const double after = o.align == WindowAlign::Before    ? 0
	                     : o.align == WindowAlign::Centred ? 0.5 * o.window
	                                                       : o.window;
	auto r = running(preset, o.speed, o.start, o.duration, earliest(c.tMin, before),
	                 latest(c.tMax, after), true, "the span less the exposure window");
	if (!r)
		return std::unexpected(r.error());
	auto shot = runningShot(c, preset, o.name, o.fps, o.camera, o.to, Easing::Linear, *r);
	if (!shot)
		return shot;
	shot->exposure.kind = ExposureKind::LongExposure;
	shot->exposure.window = o.window;
	shot->exposure.samples = o.samples;
	shot->exposure.align = o.align;
	return finish(std::move(*shot), preset);
}

Result<Shot> multipleExposure(const ShotContext &c, const MultipleExposureOptions &o)
{
	constexpr std::string_view preset = "multiple_exposure";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = samplesInRange(preset, "count", o.count); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "spacing", o.spacing); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "decay", o.decay); !ok)
		return std::unexpected(ok.error());
	const double reach = (o.count - 1) * o.spacing;
	if (reach > c.tMax - c.tMin)
		return invalid(preset, "count " + std::to_string(o.count) + " x spacing " +
		                               num(o.spacing) + " s reaches " + num(reach) +
		                               " s back, longer than the span " +
		                               spanText(c.tMin, c.tMax, " s"));
	auto r = running(preset, o.speed, o.start, o.duration, earliest(c.tMin, reach), c.tMax,
	                 true, "the span less the instants' reach");
	if (!r)
		return std::unexpected(r.error());
	auto shot = runningShot(c, preset, o.name, o.fps, o.camera, o.to, Easing::Linear, *r);
	if (!shot)
		return shot;
	shot->exposure.kind = ExposureKind::MultipleExposure;
	double weight = 1;
	double total = 0;
	for (int j = 0; j < o.count; ++j, weight *= o.decay) {
		shot->exposure.instants.push_back(ExposureInstant { -j * o.spacing, weight });
		total += weight;
	}
	for (auto &i : shot->exposure.instants)
		i.weight /= total;
	return finish(std::move(*shot), preset);
}

Result<Shot> motionCompensation(const ShotContext &c, const MotionCompensationOptions &o)
{
	constexpr std::string_view preset = "motion_compensation";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	const MotionRegion &g = o.region;
	if (g.width <= 0 || g.height <= 0 || g.x < 0 || g.y < 0 || g.x > c.width - g.width ||
	    g.y > c.height - g.height)
		return invalid(preset, "region " + std::to_string(g.width) + " x " +
		                               std::to_string(g.height) + " at (" +
		                               std::to_string(g.x) + ", " + std::to_string(g.y) +
		                               ") is empty or leaves the " +
		                               std::to_string(c.width) + " x " +
		                               std::to_string(c.height) + " output");
	auto r = running(preset, o.speed, o.start, o.duration, c.tMin, c.tMax, false,
	                 "the take's common time span");
	if (!r)
		return std::unexpected(r.error());
	auto shot = runningShot(c, preset, o.name, o.fps, o.camera, "", Easing::Linear, *r);
	if (!shot)
		return shot;
	shot->motionCompensation = g;
	return finish(std::move(*shot), preset);
}

Result<Shot> restoration(const ShotContext &c, const RestorationOptions &o)
{
	constexpr std::string_view preset = "restoration";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (o.mask.empty())
		return invalid(preset, "mask is empty: it names the image of the damaged pixels");
	auto cam = findCamera(c, preset, o.camera, middle(c), "camera");
	auto fps = outputFps(c, preset, o.fps);
	if (!cam || !fps)
		return std::unexpected(!cam ? cam.error() : fps.error());
	const auto &times = (*cam)->times;
	if (times.empty())
		return invalid(preset,
		               "camera '" + (*cam)->id + "' has no frame times in the context");
	if (o.frame < 0 || static_cast<std::size_t>(o.frame) >= times.size())
		return invalid(preset, "frame = " + std::to_string(o.frame) +
		                               " is outside camera '" + (*cam)->id +
		                               "''s frames [0, " +
		                               std::to_string(times.size() - 1) + "]");
	const double t = times[static_cast<std::size_t>(o.frame)];
	if (auto ok = timeInside(preset, "frame " + std::to_string(o.frame) + "'s time", t, c.tMin,
	                         c.tMax);
	    !ok)
		return std::unexpected(ok.error());
	Shot shot = baseShot(c, preset, o.name, *fps, 1);
	shot.camera = Path::constant((*cam)->s);
	shot.time = Path::constant(t);
	shot.restoration = Restoration { (*cam)->id, o.frame, o.mask };
	return finish(std::move(shot), preset);
}

Result<Shot> frameRateConversion(const ShotContext &c, const FrameRateConversionOptions &o)
{
	constexpr std::string_view preset = "frame_rate_conversion";
	if (auto ok = c.check(); !ok)
		return std::unexpected(ok.error());
	if (auto ok = positive(preset, "fps", o.fps); !ok)
		return std::unexpected(ok.error());
	if (auto ok = nonNegative(preset, "sourceFps", o.sourceFps); !ok)
		return std::unexpected(ok.error());
	auto cam = findCamera(c, preset, o.camera, middle(c), "camera");
	if (!cam)
		return std::unexpected(cam.error());
	std::vector<double> times;
	for (const double t : (*cam)->times)
		if (t >= c.tMin && t <= c.tMax)
			times.push_back(t);
	if (times.size() < 2)
		return invalid(preset,
		               "camera '" + (*cam)->id + "' has " + std::to_string(times.size()) +
		                       " frames inside the span " + spanText(c.tMin, c.tMax, " s") +
		                       " (at least 2 needed)");
	const double source = o.sourceFps > 0    ? o.sourceFps
	                      : (*cam)->rate > 0 ? (*cam)->rate
	                                         : std::round(1000 / medianInterval(times)) / 1000;
	if (auto ok = positive(preset, "sourceFps", source); !ok)
		return std::unexpected(ok.error());
	const double duration = static_cast<double>(times.size() - 1) / source;
	auto frames = frameCount(preset, duration, o.fps);
	if (!frames)
		return std::unexpected(frames.error());
	Shot shot = baseShot(c, preset, o.name, o.fps, *frames);
	shot.camera = Path::constant((*cam)->s);
	for (std::size_t k = 0; k < times.size(); ++k)
		shot.time.keys.push_back(
		        Keyframe { static_cast<double>(k) / source, times[k], Easing::Linear, 1 });
	return finish(std::move(shot), preset);
}

} // namespace timeslice::effects
