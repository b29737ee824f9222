// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/capture/rig.h"

#include <algorithm>
#include <cctype>
#include <exception>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "timeslice/core/take.h"

namespace timeslice::capture {

namespace {

/// A parse failure with its location already in the message.
struct ParseFailure {
	std::string message;
};

SourceLocation at(const std::string &file, const YAML::Node &node)
{
	const YAML::Mark mark = node.Mark();
	if (mark.is_null())
		return SourceLocation { file, 0, 0 };
	return SourceLocation { file, mark.line + 1, mark.column + 1 };
}

[[noreturn]] void fail(const SourceLocation &where, const std::string &what)
{
	throw ParseFailure { where.prefix() + what };
}

template <typename T> T scalar(const std::string &file, const YAML::Node &node, const char *key)
{
	if (!node.IsScalar())
		fail(at(file, node), std::string(key) + " must be a single value");
	try {
		return node.as<T>();
	} catch (const YAML::BadConversion &) {
		fail(at(file, node),
		     std::string(key) + ": '" + node.Scalar() + "' is not a " +
		             (std::is_same_v<T, std::string> ? "string" : "number"));
	}
}

void checkKeys(const std::string &file, const YAML::Node &map, const char *what,
               std::initializer_list<const char *> known)
{
	if (!map.IsMap())
		fail(at(file, map), std::string(what) + " must be a mapping of key: value");
	for (const auto &kv : map) {
		const std::string key = kv.first.Scalar();
		if (std::find_if(known.begin(), known.end(),
		                 [&](const char *k) { return key == k; }) == known.end()) {
			std::string list;
			for (const char *k : known)
				list += (list.empty() ? "" : ", ") + std::string(k);
			fail(at(file, kv.first),
			     "unknown key '" + key + "' in " + what + " (known: " + list + ")");
		}
	}
}

void applyCameraKeys(const std::string &file, const YAML::Node &node, CameraConfig &cam,
                     const char *what)
{
	checkKeys(file, node, what,
	          { "id", "backend", "device", "format", "size", "rate", "position", "angle_deg",
	            "exposure_us", "gain", "options" });
	for (const auto &kv : node) {
		const std::string key = kv.first.Scalar();
		const YAML::Node &value = kv.second;
		cam.fieldWhere[key] = at(file, value);
		if (key == "id")
			cam.id = scalar<std::string>(file, value, "id");
		else if (key == "backend")
			cam.backend = scalar<std::string>(file, value, "backend");
		else if (key == "device")
			cam.device = scalar<std::string>(file, value, "device");
		else if (key == "format") {
			auto format =
			        core::parsePixelFormat(scalar<std::string>(file, value, "format"));
			if (!format)
				fail(at(file, value), format.error().message);
			cam.format = *format;
		} else if (key == "size") {
			if (!value.IsSequence() || value.size() != 2)
				fail(at(file, value), "size must be [width, height]");
			cam.width = scalar<int>(file, value[0], "size width");
			cam.height = scalar<int>(file, value[1], "size height");
		} else if (key == "rate")
			cam.rate = scalar<double>(file, value, "rate");
		else if (key == "position") {
			// A scalar places the camera along a line or arc, [x, y] in a
			// 2-D array.
			if (value.IsSequence()) {
				if (value.size() != 2)
					fail(at(file, value),
					     "position must be a number or [x, y]");
				cam.position = scalar<double>(file, value[0], "position x");
				cam.positionY = scalar<double>(file, value[1], "position y");
			} else {
				cam.position = scalar<double>(file, value, "position");
				cam.positionY.reset();
			}
			cam.positionGiven = true;
		} else if (key == "angle_deg") {
			cam.angleDeg = scalar<double>(file, value, "angle_deg");
			cam.positionGiven = true;
		} else if (key == "exposure_us")
			cam.exposureUs = scalar<double>(file, value, "exposure_us");
		else if (key == "gain")
			cam.gain = scalar<double>(file, value, "gain");
		else if (key == "options") {
			if (!value.IsMap())
				fail(at(file, value), "options must be a mapping of key: value");
			for (const auto &opt : value) {
				const std::string name = opt.first.Scalar();
				// A list (flash: [400, 1520]) reaches the backend as
				// "400, 1520".
				if (opt.second.IsSequence()) {
					std::string joined;
					for (const auto &item : opt.second)
						joined += (joined.empty() ? "" : ", ") +
						          scalar<std::string>(
						                  file, item,
						                  ("options." + name).c_str());
					cam.options[name] = joined;
				} else
					cam.options[name] = scalar<std::string>(
					        file, opt.second, ("options." + name).c_str());
				cam.fieldWhere["options." + name] = at(file, opt.second);
			}
		}
	}
}

Rig parseRigNode(const YAML::Node &root, const std::string &file)
{
	Rig rig;
	if (!root.IsMap())
		fail(SourceLocation { file, 1, 1 }, "a rig file is a mapping with version: 1");
	checkKeys(file, root, "the rig", { "version", "name", "recording", "defaults", "cameras" });
	if (!root["version"])
		fail(at(file, root), "missing 'version: 1'");
	rig.version = scalar<int>(file, root["version"], "version");
	if (rig.version != Rig::kVersion)
		fail(at(file, root["version"]), "rig version " + std::to_string(rig.version) +
		                                        " is not supported (this build reads 1)");
	if (root["name"])
		rig.name = scalar<std::string>(file, root["name"], "name");
	if (const YAML::Node rec = root["recording"]) {
		checkKeys(file, rec, "recording",
		          { "codec", "layout", "queue_depth", "min_free_mb", "sync_interval_ms" });
		rig.recording.where = at(file, rec);
		if (rec["codec"])
			rig.recording.codec = scalar<std::string>(file, rec["codec"], "codec");
		if (rec["layout"])
			rig.recording.layout = scalar<std::string>(file, rec["layout"], "layout");
		if (rec["queue_depth"])
			rig.recording.queueDepth =
			        scalar<int>(file, rec["queue_depth"], "queue_depth");
		if (rec["min_free_mb"])
			rig.recording.minFreeMb =
			        scalar<std::uint64_t>(file, rec["min_free_mb"], "min_free_mb");
		if (rec["sync_interval_ms"])
			rig.recording.syncIntervalMs =
			        scalar<int>(file, rec["sync_interval_ms"], "sync_interval_ms");
	}
	CameraConfig defaults;
	if (const YAML::Node d = root["defaults"])
		applyCameraKeys(file, d, defaults, "defaults");
	const YAML::Node cameras = root["cameras"];
	if (!cameras)
		fail(at(file, root), "missing 'cameras:' (a list of cameras)");
	if (!cameras.IsSequence())
		fail(at(file, cameras), "cameras must be a list");
	int index = 0;
	for (const auto &node : cameras) {
		CameraConfig cam = defaults;
		cam.where = at(file, node);
		// A camera without a position sits at its index along the rig.
		if (!node.IsMap() || !node["position"])
			cam.position = index;
		applyCameraKeys(file, node, cam, "a camera");
		if (cam.id.empty())
			fail(cam.where, "camera " + std::to_string(index) + " has no id");
		rig.cameras.push_back(std::move(cam));
		++index;
	}
	return rig;
}

std::string issue(const CameraConfig &cam, std::string_view field, const std::string &what)
{
	return cam.locate(field).prefix() + "camera '" + cam.id + "': " + what;
}

/// What is wrong with the rig's recording settings, into \p problems.
void checkRecording(const RecordingSettings &recording, std::vector<std::string> &problems)
{
	if (recording.codec != "raw" && recording.codec != "ffv1")
		problems.push_back(recording.where.prefix() + "codec '" + recording.codec +
		                   "' is unknown (raw, ffv1)");
	else if (recording.codec == "ffv1" && !core::ffv1StorageAvailable())
		problems.push_back(recording.where.prefix() +
		                   "codec 'ffv1' needs FFmpeg's libavcodec, which this build does "
		                   "not have (raw, or build with FFmpeg)");
	if (recording.layout != "per-camera")
		problems.push_back(recording.where.prefix() + "layout '" + recording.layout +
		                   "' is unknown (per-camera)");
	if (recording.queueDepth < 1 || recording.queueDepth > 4096)
		problems.push_back(recording.where.prefix() + "queue_depth " +
		                   std::to_string(recording.queueDepth) +
		                   " is out of range (1..4096)");
	if (recording.syncIntervalMs < 0 || recording.syncIntervalMs > 10000)
		problems.push_back(recording.where.prefix() + "sync_interval_ms " +
		                   std::to_string(recording.syncIntervalMs) +
		                   " is out of range (0 = every frame .. 10000)");
}

/// What is wrong with camera \p i's id: none, not a plain folder name, or
/// used by an earlier camera; into \p problems.
void checkCameraId(const std::vector<CameraConfig> &cameras, std::size_t i,
                   std::vector<std::string> &problems)
{
	const CameraConfig &cam = cameras[i];
	if (cam.id.empty())
		problems.push_back(cam.where.prefix() + "camera " + std::to_string(i) +
		                   " has no id");
	// The id names the camera's folder inside the take: a plain name (the
	// take writer's rule), never a path out of the take.
	const bool plainId = cam.id.size() <= 64 && cam.id != "." && cam.id != ".." &&
	                     std::all_of(cam.id.begin(), cam.id.end(), [](unsigned char c) {
		                     return std::isalnum(c) || c == '_' || c == '-' || c == '.';
	                     });
	if (!cam.id.empty() && !plainId)
		problems.push_back(issue(cam, "id",
		                         "the id must be a plain folder name of at most 64 "
		                         "letters, digits, '_', '-' or '.'"));
	for (std::size_t k = 0; k < i; ++k)
		if (cameras[k].id == cam.id) {
			const SourceLocation &first = cameras[k].locate("id");
			problems.push_back(
			        issue(cam, "id",
			              "duplicate camera id (first used" +
			                      (first.line ? " at line " + std::to_string(first.line)
			                                  : std::string {}) +
			                      ")"));
		}
}

/// What is wrong with \p cam's backend (one of \p backends), size, rate,
/// exposure and gain; into \p problems.
void checkCameraSettings(const CameraConfig &cam, const std::vector<std::string> &backends,
                         std::vector<std::string> &problems)
{
	if (std::find(backends.begin(), backends.end(), cam.backend) == backends.end()) {
		std::string list;
		for (const auto &b : backends)
			list += (list.empty() ? "" : ", ") + b;
		problems.push_back(issue(cam, "backend",
		                         cam.backend.empty()
		                                 ? "no backend (known: " + list + ")"
		                                 : "unknown backend '" + cam.backend +
		                                           "' (this build has: " + list + ")"));
	}
	if (cam.width < 16 || cam.height < 16 || cam.width > 16384 || cam.height > 16384)
		problems.push_back(issue(cam, "size",
		                         "size " + std::to_string(cam.width) + "x" +
		                                 std::to_string(cam.height) +
		                                 " is out of range (16..16384 per side)"));
	else if (cam.format == PixelFormat::BayerRggb8 && (cam.width % 2 || cam.height % 2))
		problems.push_back(issue(cam, "size",
		                         "Bayer frames need an even width and height, not " +
		                                 std::to_string(cam.width) + "x" +
		                                 std::to_string(cam.height)));
	if (!(cam.rate > 0 && cam.rate <= 1000))
		problems.push_back(issue(cam, "rate",
		                         "rate " + std::to_string(cam.rate) +
		                                 " frames/s is out of range (0 < rate <= 1000)"));
	if (!(cam.exposureUs >= 0 && cam.exposureUs <= 10'000'000))
		problems.push_back(
		        issue(cam, "exposure_us",
		              "exposure " + std::to_string(cam.exposureUs) +
		                      " us is out of range (0..10 s; 0 = device default)"));
	if (!(cam.gain >= 0 && cam.gain <= 48))
		problems.push_back(
		        issue(cam, "gain",
		              "gain " + std::to_string(cam.gain) + " dB is out of range (0..48)"));
}

} // namespace

core::Validation Rig::validate() const
{
	std::vector<std::string> problems;
	const SourceLocation fileOnly { file.string(), 0, 0 };
	if (version != kVersion)
		problems.push_back(fileOnly.prefix() + "rig version " + std::to_string(version) +
		                   " is not supported");
	if (cameras.empty())
		problems.push_back(fileOnly.prefix() + "the rig has no cameras");
	checkRecording(recording, problems);
	const auto backends = backendNames();
	for (std::size_t i = 0; i < cameras.size(); ++i) {
		checkCameraId(cameras, i, problems);
		checkCameraSettings(cameras[i], backends, problems);
	}
	if (problems.empty())
		return {};
	std::string message;
	for (const auto &p : problems)
		message += (message.empty() ? "" : "\n") + p;
	return core::Validation { core::Validity::Invalid, message };
}

Result<Rig> parseRig(const std::string &text, const std::string &sourceName)
{
	try {
		Rig rig = parseRigNode(YAML::Load(text), sourceName);
		rig.file = sourceName;
		rig.text = text;
		const core::Validation v = rig.validate();
		if (!v.ok())
			return core::makeError(ErrorCode::InvalidData, v.message);
		return rig;
	} catch (const ParseFailure &f) {
		return core::makeError(ErrorCode::InvalidData, f.message);
	} catch (const YAML::Exception &e) {
		const SourceLocation where { sourceName, e.mark.is_null() ? 0 : e.mark.line + 1,
			                     e.mark.is_null() ? 0 : e.mark.column + 1 };
		return core::makeError(ErrorCode::InvalidData,
		                       where.prefix() + "YAML syntax error: " + e.msg);
	} catch (const std::exception &e) {
		return core::makeError(ErrorCode::InvalidData,
		                       sourceName + ": cannot read rig (" + e.what() + ")");
	}
}

Result<Rig> loadRig(const std::filesystem::path &file)
{
	std::error_code ec;
	if (!std::filesystem::is_regular_file(file, ec))
		return core::makeError(ErrorCode::NotFound, file.string() + ": no such rig file");
	std::ifstream in(file, std::ios::binary);
	if (!in)
		return core::makeError(ErrorCode::IoError,
		                       file.string() + ": cannot read rig file");
	std::ostringstream s;
	s << in.rdbuf();
	return parseRig(s.str(), file.string());
}

} // namespace timeslice::capture
