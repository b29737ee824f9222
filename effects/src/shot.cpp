// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/shot.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "timeslice/core/internal/file_io.h"

namespace timeslice::effects {

namespace {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;
using core::Result;
using nlohmann::json;
/// Written in the order of the fields (format and version first).
using OrderedJson = nlohmann::ordered_json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <typename E> struct Named {
	E value;
	std::string_view name;
};

constexpr std::array<Named<Easing>, 6> kEasings = { {
	{ Easing::Linear, "linear" },
	{ Easing::EaseInOut, "ease_in_out" },
	{ Easing::EaseIn, "ease_in" },
	{ Easing::EaseOut, "ease_out" },
	{ Easing::Hold, "hold" },
	{ Easing::Quadratic, "quadratic" },
} };

constexpr std::array<Named<WindowAlign>, 3> kAligns = { {
	{ WindowAlign::Centred, "centred" },
	{ WindowAlign::Before, "before" },
	{ WindowAlign::After, "after" },
} };

constexpr std::array<Named<ExposureKind>, 6> kKinds = { {
	{ ExposureKind::Plain, "plain" },
	{ ExposureKind::TimeBlur, "time_blur" },
	{ ExposureKind::SpaceBlur, "space_blur" },
	{ ExposureKind::SpaceTimeBlur, "space_time_blur" },
	{ ExposureKind::LongExposure, "long_exposure" },
	{ ExposureKind::MultipleExposure, "multiple_exposure" },
} };

template <typename E, std::size_t N>
std::string_view nameOf(const std::array<Named<E>, N> &table, E value)
{
	for (const auto &entry : table)
		if (entry.value == value)
			return entry.name;
	return "unknown";
}

template <typename E, std::size_t N>
Result<E> parseName(const std::array<Named<E>, N> &table, std::string_view name,
                    std::string_view what)
{
	std::string known;
	for (const auto &entry : table) {
		if (entry.name == name)
			return entry.value;
		known += (known.empty() ? "" : ", ") + std::string(entry.name);
	}
	return makeError(ErrorCode::InvalidArgument, "unknown " + std::string(what) + " '" +
	                                                     std::string(name) +
	                                                     "' (known: " + known + ")");
}

/// \p v as the shortest text that reads back to it.
std::string num(double v)
{
	std::array<char, 32> buf {};
	const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
	return ec == std::errc {} ? std::string(buf.data(), end) : std::string("?");
}

bool finite(double v)
{
	return std::isfinite(v);
}

Result<void> invalid(std::string message)
{
	return makeError(ErrorCode::InvalidArgument, std::move(message));
}

bool usesSamples(ExposureKind kind)
{
	return kind == ExposureKind::TimeBlur || kind == ExposureKind::SpaceBlur ||
	       kind == ExposureKind::SpaceTimeBlur || kind == ExposureKind::LongExposure;
}

/// [a, b] of a window of \p length whose instant is \p at.
std::pair<double, double> window(WindowAlign align, double at, double length)
{
	switch (align) {
	case WindowAlign::Before:
		return { at - length, at };
	case WindowAlign::After:
		return { at, at + length };
	case WindowAlign::Centred:
		break;
	}
	return { at - 0.5 * length, at + 0.5 * length };
}

/// \p w cut to [lo, hi]; a window wholly outside collapses onto the
/// nearest end.
std::pair<double, double> cut(std::pair<double, double> w, double lo, double hi)
{
	const double a = std::clamp(w.first, lo, hi);
	const double b = std::clamp(w.second, lo, hi);
	return { a, std::max(a, b) };
}

/// Midpoint \p k of \p n equal parts of [a, b].
double midpoint(std::pair<double, double> w, int k, int n)
{
	return w.first + (k + 0.5) * (w.second - w.first) / n;
}

// ---- JSON reading ------------------------------------------------------

/// A malformed field found while reading; caught in shotFromJson() and
/// turned into an InvalidData error there, so it never leaves this file.
struct FieldError {
	std::string field;
	std::string problem;
};

std::string typeName(const json &j)
{
	if (j.is_number_integer())
		return "an integer";
	if (j.is_number())
		return "a number";
	if (j.is_string())
		return "a string";
	if (j.is_boolean())
		return "a boolean";
	if (j.is_array())
		return "an array";
	if (j.is_object())
		return "an object";
	return "null";
}

std::string join(const std::string &parent, const char *key)
{
	return parent.empty() ? std::string(key) : parent + "." + key;
}

const json &member(const json &obj, const char *key, const std::string &parent)
{
	const auto it = obj.find(key);
	if (it == obj.end())
		throw FieldError { join(parent, key), "is missing" };
	return *it;
}

void expectType(bool ok, const json &j, const std::string &field, const char *expected)
{
	if (!ok)
		throw FieldError { field,
			           std::string("must be ") + expected + ", not " + typeName(j) };
}

const json &object(const json &obj, const char *key, const std::string &parent)
{
	const json &j = member(obj, key, parent);
	expectType(j.is_object(), j, join(parent, key), "an object");
	return j;
}

const json &array(const json &obj, const char *key, const std::string &parent)
{
	const json &j = member(obj, key, parent);
	expectType(j.is_array(), j, join(parent, key), "an array");
	return j;
}

double numberOf(const json &j, const std::string &field)
{
	expectType(j.is_number(), j, field, "a number");
	return j.get<double>();
}

double number(const json &obj, const char *key, const std::string &parent)
{
	return numberOf(member(obj, key, parent), join(parent, key));
}

int integer(const json &obj, const char *key, const std::string &parent)
{
	const json &j = member(obj, key, parent);
	const std::string field = join(parent, key);
	expectType(j.is_number_integer(), j, field, "an integer");
	if (j.is_number_unsigned()) {
		if (j.get<std::uint64_t>() >
		    static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
			throw FieldError { field, "is too large" };
		return static_cast<int>(j.get<std::uint64_t>());
	}
	const auto v = j.get<std::int64_t>();
	if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
		throw FieldError { field, "is out of range" };
	return static_cast<int>(v);
}

std::string text(const json &obj, const char *key, const std::string &parent)
{
	const json &j = member(obj, key, parent);
	expectType(j.is_string(), j, join(parent, key), "a string");
	return j.get<std::string>();
}

bool boolean(const json &obj, const char *key, const std::string &parent)
{
	const json &j = member(obj, key, parent);
	expectType(j.is_boolean(), j, join(parent, key), "a boolean");
	return j.get<bool>();
}

/// The optional member \p key read by \p read, or \p fallback when absent.
template <typename T, typename F>
T optionalField(const json &obj, const char *key, const std::string &parent, T fallback, F read)
{
	return obj.contains(key) ? read(obj, key, parent) : fallback;
}

template <typename E, std::size_t N>
E enumerated(const std::array<Named<E>, N> &table, const json &obj, const char *key,
             const std::string &parent, std::string_view what)
{
	const std::string name = text(obj, key, parent);
	auto value = parseName(table, name, what);
	if (!value)
		throw FieldError { join(parent, key), value.error().message };
	return *value;
}

Path pathFromJson(const json &obj, const char *key)
{
	const json &keys = array(obj, key, "");
	Path path;
	for (std::size_t i = 0; i < keys.size(); ++i) {
		const std::string field = std::string(key) + "[" + std::to_string(i) + "]";
		const json &k = keys[i];
		expectType(k.is_object(), k, field, "an object");
		Keyframe kf;
		kf.at = number(k, "at", field);
		kf.value = number(k, "value", field);
		kf.easing = k.contains("easing")
		                    ? enumerated(kEasings, k, "easing", field, "easing")
		                    : Easing::Linear;
		kf.slope = optionalField(k, "slope", field, 1.0, number);
		path.keys.push_back(kf);
	}
	return path;
}

Exposure exposureFromJson(const json &obj)
{
	const std::string p = "exposure";
	const json &j = object(obj, "exposure", "");
	Exposure e;
	e.kind = enumerated(kKinds, j, "kind", p, "exposure kind");
	e.samples = optionalField(j, "samples", p, e.samples, integer);
	e.shutter = optionalField(j, "shutter", p, e.shutter, number);
	e.span = optionalField(j, "span", p, e.span, number);
	e.window = optionalField(j, "window", p, e.window, number);
	if (j.contains("align"))
		e.align = enumerated(kAligns, j, "align", p, "window alignment");
	e.instantsAbsolute = optionalField(j, "instants_absolute", p, false, boolean);
	if (j.contains("instants")) {
		const json &list = array(j, "instants", p);
		for (std::size_t i = 0; i < list.size(); ++i) {
			const std::string field = p + ".instants[" + std::to_string(i) + "]";
			expectType(list[i].is_object(), list[i], field, "an object");
			e.instants.push_back(ExposureInstant {
			        number(list[i], "t", field),
			        optionalField(list[i], "weight", field, 1.0, number) });
		}
	}
	return e;
}

Shot shotFromObject(const json &j)
{
	Shot shot;
	shot.version = integer(j, "version", "");
	if (shot.version < 1)
		throw FieldError { "version", "is " + std::to_string(shot.version) +
			                              "; shot versions start at 1" };
	shot.name = optionalField(j, "name", "", std::string {}, text);
	shot.preset = optionalField(j, "preset", "", std::string {}, text);
	if (j.contains("take")) {
		const json &t = object(j, "take", "");
		shot.take.path = optionalField(t, "path", "take", std::string {}, text);
		shot.take.name = optionalField(t, "name", "take", std::string {}, text);
		shot.take.startTimeUtc =
		        optionalField(t, "start_time_utc", "take", std::string {}, text);
	}
	shot.width = integer(j, "width", "");
	shot.height = integer(j, "height", "");
	shot.fps = number(j, "fps", "");
	shot.frames = integer(j, "frames", "");
	const json &limits = object(j, "limits", "");
	shot.limits.sMin = number(limits, "s_min", "limits");
	shot.limits.sMax = number(limits, "s_max", "limits");
	shot.limits.tMin = number(limits, "t_min", "limits");
	shot.limits.tMax = number(limits, "t_max", "limits");
	shot.camera = pathFromJson(j, "camera");
	shot.time = pathFromJson(j, "time");
	shot.exposure = exposureFromJson(j);
	if (j.contains("motion_compensation") && !j["motion_compensation"].is_null()) {
		const std::string p = "motion_compensation";
		const json &m = object(j, "motion_compensation", "");
		MotionRegion r;
		r.x = integer(m, "x", p);
		r.y = integer(m, "y", p);
		r.width = integer(m, "width", p);
		r.height = integer(m, "height", p);
		r.anchorAt = optionalField(m, "anchor_at", p, 0.0, number);
		shot.motionCompensation = r;
	}
	if (j.contains("restoration") && !j["restoration"].is_null()) {
		const std::string p = "restoration";
		const json &m = object(j, "restoration", "");
		shot.restoration = Restoration { text(m, "camera", p), integer(m, "frame", p),
			                         text(m, "mask", p) };
	}
	if (j.contains("notes")) {
		const json &notes = object(j, "notes", "");
		for (const auto &[key, value] : notes.items()) {
			expectType(value.is_string(), value, "notes." + key, "a string");
			shot.notes[key] = value.get<std::string>();
		}
	}
	return shot;
}

// ---- JSON writing ------------------------------------------------------

OrderedJson pathToJson(const Path &path)
{
	OrderedJson keys = OrderedJson::array();
	for (const auto &k : path.keys) {
		OrderedJson key { { "at", k.at },
			          { "value", k.value },
			          { "easing", std::string(easingName(k.easing)) } };
		if (k.easing == Easing::Quadratic || k.slope != 1)
			key["slope"] = k.slope;
		keys.push_back(std::move(key));
	}
	return keys;
}

OrderedJson exposureToJson(const Exposure &e)
{
	OrderedJson instants = OrderedJson::array();
	for (const auto &i : e.instants)
		instants.push_back(OrderedJson { { "t", i.t }, { "weight", i.weight } });
	return OrderedJson { { "kind", std::string(exposureKindName(e.kind)) },
		             { "samples", e.samples },
		             { "shutter", e.shutter },
		             { "span", e.span },
		             { "window", e.window },
		             { "align", std::string(windowAlignName(e.align)) },
		             { "instants", instants },
		             { "instants_absolute", e.instantsAbsolute } };
}

// ---- Files ---------------------------------------------------------------

fs::path temporarySibling(const fs::path &path)
{
	static std::atomic<unsigned> counter { 0 };
	const unsigned n = counter.fetch_add(1, std::memory_order_relaxed);
	// Appended piece by piece: GCC 12 reports a false -Wrestrict for "." + string.
	std::string name(1, '.');
	name += path.filename().string();
	name += ".tmp-";
	name += std::to_string(::getpid());
	name += '-';
	name += std::to_string(n);
	return path.parent_path() / name;
}

Result<void> writeAtomic(const fs::path &path, const std::string &text)
{
	const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
	std::error_code ec;
	if (!fs::is_directory(folder, ec))
		return makeError(ErrorCode::IoError, path.string() + ": cannot write, folder " +
		                                             folder.string() + " does not exist");
	const fs::path tmp = temporarySibling(path);
	const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::strerror(errno) + ")");
	int err = core::internal::writeAllAndSync(
	        fd, reinterpret_cast<const std::uint8_t *>(text.data()), text.size());
	if (::close(fd) != 0 && err == 0)
		err = errno;
	if (err == 0) {
		fs::rename(tmp, path, ec);
		if (!ec)
			return {};
	}
	std::error_code ignored;
	fs::remove(tmp, ignored);
	return makeError(ErrorCode::IoError,
	                 path.string() + ": cannot write (" +
	                         (err != 0 ? std::string(std::strerror(err)) : ec.message()) + ")");
}

} // namespace

// ---- Names and easing ------------------------------------------------------

std::string_view easingName(Easing easing)
{
	return nameOf(kEasings, easing);
}

Result<Easing> parseEasing(std::string_view name)
{
	return parseName(kEasings, name, "easing");
}

std::string_view windowAlignName(WindowAlign align)
{
	return nameOf(kAligns, align);
}

Result<WindowAlign> parseWindowAlign(std::string_view name)
{
	return parseName(kAligns, name, "window alignment");
}

std::string_view exposureKindName(ExposureKind kind)
{
	return nameOf(kKinds, kind);
}

Result<ExposureKind> parseExposureKind(std::string_view name)
{
	return parseName(kKinds, name, "exposure kind");
}

double ease(Easing easing, double u, double slope)
{
	u = std::clamp(u, 0.0, 1.0);
	switch (easing) {
	case Easing::Linear:
		return u;
	case Easing::EaseInOut:
		return u * u * (3 - 2 * u);
	case Easing::EaseIn:
		return u * u;
	case Easing::EaseOut:
		return u * (2 - u);
	case Easing::Hold:
		return u < 1 ? 0 : 1;
	case Easing::Quadratic:
		return u * (slope + (1 - slope) * u);
	}
	return u;
}

// ---- Path ------------------------------------------------------------------

Path Path::constant(double value)
{
	return Path { { Keyframe { 0, value, Easing::Linear, 1 } } };
}

double Path::valueAt(double at) const
{
	if (keys.empty() || std::isnan(at))
		return kNaN;
	if (at <= keys.front().at)
		return keys.front().value;
	if (at >= keys.back().at)
		return keys.back().value;
	// The segment [keys[i].at, keys[i + 1].at) holding at.
	const auto next = std::upper_bound(keys.begin(), keys.end(), at,
	                                   [](double a, const Keyframe &k) { return a < k.at; });
	const Keyframe &k0 = *(next - 1);
	const Keyframe &k1 = *next;
	const double u = (at - k0.at) / (k1.at - k0.at);
	const double v = k0.value + ease(k0.easing, u, k0.slope) * (k1.value - k0.value);
	// Rounding must not carry the value past the segment's range.
	return std::clamp(v, std::min(k0.value, k1.value), std::max(k0.value, k1.value));
}

std::pair<double, double> Path::range() const
{
	if (keys.empty())
		return { kNaN, kNaN };
	const auto [lo, hi] = std::minmax_element(
	        keys.begin(), keys.end(),
	        [](const Keyframe &a, const Keyframe &b) { return a.value < b.value; });
	return { lo->value, hi->value };
}

Result<void> Path::validate(std::string_view field) const
{
	const std::string f(field);
	if (keys.empty())
		return invalid(f + " has no keyframes (it needs at least one)");
	for (std::size_t i = 0; i < keys.size(); ++i) {
		const Keyframe &k = keys[i];
		const std::string at = f + "[" + std::to_string(i) + "]";
		if (!finite(k.at))
			return invalid(at + ".at must be finite (is " + num(k.at) + ")");
		if (!finite(k.value))
			return invalid(at + ".value must be finite (is " + num(k.value) + ")");
		if (!finite(k.slope) ||
		    (k.easing == Easing::Quadratic && !(k.slope >= 0 && k.slope <= 2)))
			return invalid(at + ".slope must be in [0, 2] (is " + num(k.slope) + ")");
		if (i > 0 && !(k.at > keys[i - 1].at))
			return invalid(at + ".at must be later than " + f + "[" +
			               std::to_string(i - 1) + "].at (" + num(k.at) +
			               " <= " + num(keys[i - 1].at) + "): keys must be sorted");
	}
	return {};
}

// ---- Exposure --------------------------------------------------------------

Result<void> Exposure::validate() const
{
	if (!finite(shutter) || !finite(span) || !finite(window))
		return invalid("exposure.shutter, span and window must be finite (are " +
		               num(shutter) + ", " + num(span) + ", " + num(window) + ")");
	if (usesSamples(kind) && (samples < 1 || samples > kMaxSamples))
		return invalid("exposure.samples must be in [1, " + std::to_string(kMaxSamples) +
		               "] (is " + std::to_string(samples) + ")");
	const bool shuttered = kind == ExposureKind::TimeBlur ||
	                       kind == ExposureKind::SpaceTimeBlur ||
	                       (kind == ExposureKind::SpaceBlur && span == 0);
	if (shuttered && !(shutter > 0))
		return invalid("exposure.shutter must be > 0 (is " + num(shutter) + ")");
	if (kind == ExposureKind::SpaceBlur && !(span >= 0))
		return invalid("exposure.span must be >= 0 (is " + num(span) + ")");
	if (kind == ExposureKind::LongExposure && !(window > 0))
		return invalid("exposure.window must be > 0 seconds (is " + num(window) + ")");
	for (std::size_t i = 0; i < instants.size(); ++i) {
		const std::string at = "exposure.instants[" + std::to_string(i) + "]";
		if (!finite(instants[i].t))
			return invalid(at + ".t must be finite (is " + num(instants[i].t) + ")");
		if (!finite(instants[i].weight) || !(instants[i].weight > 0))
			return invalid(at + ".weight must be finite and > 0 (is " +
			               num(instants[i].weight) + ")");
	}
	if (kind == ExposureKind::MultipleExposure) {
		if (instants.empty())
			return invalid("exposure.instants is empty (a multiple exposure needs at "
			               "least one instant)");
		if (instants.size() > static_cast<std::size_t>(kMaxSamples))
			return invalid("exposure.instants holds " +
			               std::to_string(instants.size()) + " instants (at most " +
			               std::to_string(kMaxSamples) + ")");
	}
	return {};
}

// ---- Shot ------------------------------------------------------------------

std::vector<Sample> Shot::frameSamples(int frame) const
{
	const double u = outputTime(frame);
	const double s = camera.valueAt(u);
	const double t = time.valueAt(u);
	std::vector<Sample> out;
	const int n = exposure.samples;
	// The shutter window in output time, cut to the shot's output span.
	const auto shutterWindow = [&] {
		return cut(window(exposure.align, u, exposure.shutter / fps), 0,
		           outputTime(frames - 1));
	};
	switch (exposure.kind) {
	case ExposureKind::Plain:
		out.push_back({ s, t, 1.0 });
		break;
	case ExposureKind::TimeBlur:
	case ExposureKind::SpaceTimeBlur: {
		const bool moveCamera = exposure.kind == ExposureKind::SpaceTimeBlur;
		const auto w = shutterWindow();
		for (int k = 0; k < n; ++k) {
			const double uk = midpoint(w, k, n);
			out.push_back(
			        { moveCamera ? camera.valueAt(uk) : s, time.valueAt(uk), 1.0 / n });
		}
		break;
	}
	case ExposureKind::SpaceBlur: {
		if (exposure.span > 0) {
			const auto w = cut(window(exposure.align, s, exposure.span), limits.sMin,
			                   limits.sMax);
			for (int k = 0; k < n; ++k)
				out.push_back({ midpoint(w, k, n), t, 1.0 / n });
		} else {
			const auto w = shutterWindow();
			for (int k = 0; k < n; ++k)
				out.push_back({ camera.valueAt(midpoint(w, k, n)), t, 1.0 / n });
		}
		break;
	}
	case ExposureKind::LongExposure: {
		const auto w =
		        cut(window(exposure.align, t, exposure.window), limits.tMin, limits.tMax);
		for (int k = 0; k < n; ++k)
			out.push_back({ s, midpoint(w, k, n), 1.0 / n });
		break;
	}
	case ExposureKind::MultipleExposure: {
		double total = 0;
		for (const auto &i : exposure.instants)
			total += i.weight;
		for (const auto &i : exposure.instants)
			out.push_back(
			        { s, exposure.instantsAbsolute ? i.t : t + i.t, i.weight / total });
		break;
	}
	}
	for (auto &sample : out) {
		sample.s = std::clamp(sample.s, limits.sMin, limits.sMax);
		sample.t = std::clamp(sample.t, limits.tMin, limits.tMax);
	}
	return out;
}

Result<void> Shot::validate() const
{
	if (version != kVersion)
		return invalid("version must be " + std::to_string(kVersion) + " (is " +
		               std::to_string(version) + ")");
	if (width <= 0 || height <= 0)
		return invalid("width and height must be > 0 (are " + std::to_string(width) +
		               " x " + std::to_string(height) + ")");
	// The renderers hold whole frames (and GL textures of this size at most).
	if (width > kMaxSide || height > kMaxSide)
		return invalid("width and height must be at most " + std::to_string(kMaxSide) +
		               " (are " + std::to_string(width) + " x " + std::to_string(height) +
		               ")");
	if (!finite(fps) || !(fps > 0))
		return invalid("fps must be finite and > 0 (is " + num(fps) + ")");
	if (frames <= 0)
		return invalid("frames must be > 0 (is " + std::to_string(frames) + ")");
	const ShotLimits &l = limits;
	if (!finite(l.sMin) || !finite(l.sMax) || !(l.sMin <= l.sMax))
		return invalid("limits.s_min and s_max must be finite with s_min <= s_max (are " +
		               num(l.sMin) + ", " + num(l.sMax) + ")");
	if (!finite(l.tMin) || !finite(l.tMax) || !(l.tMin <= l.tMax))
		return invalid("limits.t_min and t_max must be finite with t_min <= t_max (are " +
		               num(l.tMin) + ", " + num(l.tMax) + ")");
	const auto checkPath = [](const Path &path, std::string_view field, double lo,
	                          double hi) -> Result<void> {
		if (auto ok = path.validate(field); !ok)
			return ok;
		for (std::size_t i = 0; i < path.keys.size(); ++i)
			if (path.keys[i].value < lo || path.keys[i].value > hi)
				return invalid(std::string(field) + "[" + std::to_string(i) +
				               "].value " + num(path.keys[i].value) +
				               " is outside the limits [" + num(lo) + ", " +
				               num(hi) + "]");
		return {};
	};
	if (auto ok = checkPath(camera, "camera", l.sMin, l.sMax); !ok)
		return ok;
	if (auto ok = checkPath(time, "time", l.tMin, l.tMax); !ok)
		return ok;
	if (auto ok = exposure.validate(); !ok)
		return ok;
	if (motionCompensation) {
		const MotionRegion &r = *motionCompensation;
		if (r.width <= 0 || r.height <= 0 || r.x < 0 || r.y < 0 || r.x > width - r.width ||
		    r.y > height - r.height)
			return invalid("motion_compensation: the region " +
			               std::to_string(r.width) + " x " + std::to_string(r.height) +
			               " at (" + std::to_string(r.x) + ", " + std::to_string(r.y) +
			               ") is empty or leaves the " + std::to_string(width) + " x " +
			               std::to_string(height) + " output");
		if (!finite(r.anchorAt))
			return invalid("motion_compensation.anchor_at must be finite (is " +
			               num(r.anchorAt) + ")");
	}
	if (restoration) {
		if (restoration->camera.empty())
			return invalid("restoration.camera is empty");
		if (restoration->frame < 0)
			return invalid("restoration.frame must be >= 0 (is " +
			               std::to_string(restoration->frame) + ")");
		if (restoration->mask.empty())
			return invalid("restoration.mask is empty (it names the mask image)");
	}
	return {};
}

// ---- JSON and files ----------------------------------------------------------

std::string shotToJson(const Shot &shot)
{
	OrderedJson notes = OrderedJson::object();
	for (const auto &[key, value] : shot.notes)
		notes[key] = value;
	OrderedJson j { { "format", "timeslice-shot" },
		        { "version", shot.version },
		        { "name", shot.name },
		        { "preset", shot.preset },
		        { "take",
		          { { "path", shot.take.path },
		            { "name", shot.take.name },
		            { "start_time_utc", shot.take.startTimeUtc } } },
		        { "width", shot.width },
		        { "height", shot.height },
		        { "fps", shot.fps },
		        { "frames", shot.frames },
		        { "limits",
		          { { "s_min", shot.limits.sMin },
		            { "s_max", shot.limits.sMax },
		            { "t_min", shot.limits.tMin },
		            { "t_max", shot.limits.tMax } } },
		        { "camera", pathToJson(shot.camera) },
		        { "time", pathToJson(shot.time) },
		        { "exposure", exposureToJson(shot.exposure) },
		        { "notes", notes } };
	if (const auto &r = shot.motionCompensation)
		j["motion_compensation"] = OrderedJson { { "x", r->x },
			                                 { "y", r->y },
			                                 { "width", r->width },
			                                 { "height", r->height },
			                                 { "anchor_at", r->anchorAt } };
	if (const auto &r = shot.restoration)
		j["restoration"] = OrderedJson { { "camera", r->camera },
			                         { "frame", r->frame },
			                         { "mask", r->mask } };
	return j.dump(2) + "\n";
}

Result<Shot> shotFromJson(const std::string &text, const std::string &source)
{
	json j;
	try {
		j = json::parse(text);
	} catch (const json::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 source + ": not valid JSON (" + std::string(e.what()) + ")");
	}
	if (!j.is_object() || !j.contains("format") || j["format"] != "timeslice-shot")
		return makeError(ErrorCode::InvalidData,
		                 source + ": not a Timeslice shot (no \"format\": "
		                          "\"timeslice-shot\")");
	// A newer version may have changed any other field: it is told first.
	if (const auto v = j.find("version");
	    v != j.end() && v->is_number_integer() && *v > Shot::kVersion)
		return makeError(ErrorCode::InvalidData,
		                 source + ": written by a newer Timeslice (version " + v->dump() +
		                         "; this build reads " + std::to_string(Shot::kVersion) +
		                         ")");
	Shot shot;
	try {
		shot = shotFromObject(j);
	} catch (const FieldError &e) {
		return makeError(ErrorCode::InvalidData,
		                 source + ": field \"" + e.field + "\" " + e.problem);
	} catch (const json::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 source + ": corrupt shot (" + std::string(e.what()) + ")");
	}
	if (auto ok = shot.validate(); !ok)
		return makeError(ErrorCode::InvalidData, source + ": " + ok.error().message);
	return shot;
}

Result<Shot> loadShot(const fs::path &path)
{
	std::error_code ec;
	const auto status = fs::status(path, ec);
	if (status.type() == fs::file_type::not_found)
		return makeError(ErrorCode::NotFound, path.string() + ": no such file");
	if (status.type() != fs::file_type::regular)
		return makeError(ErrorCode::IoError, path.string() + ": not a regular file");
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot be read (" + std::strerror(errno) + ")");
	std::ostringstream s;
	s << in.rdbuf();
	if (in.bad())
		return makeError(ErrorCode::IoError, path.string() + ": reading failed");
	return shotFromJson(s.str(), path.string());
}

Result<void> saveShot(const fs::path &path, const Shot &shot)
{
	if (auto ok = shot.validate(); !ok)
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": the shot is not valid: " + ok.error().message);
	return writeAtomic(path, shotToJson(shot));
}

} // namespace timeslice::effects
