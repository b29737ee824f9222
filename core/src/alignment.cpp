// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "io_internal.h"

namespace timeslice::core {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char *kMethodNames[] = { "timestamps", "audio", "visual", "manual" };

} // namespace

std::string_view alignmentMethodName(AlignmentMethod method)
{
	return kMethodNames[static_cast<int>(method)];
}

Result<AlignmentMethod> parseAlignmentMethod(std::string_view name)
{
	for (int i = 0; i < 4; ++i)
		if (name == kMethodNames[i])
			return static_cast<AlignmentMethod>(i);
	return makeError(ErrorCode::InvalidArgument,
	                 "unknown alignment method '" + std::string(name) +
	                         "' (known: timestamps, audio, visual, manual)");
}

const CameraAlignment *TakeAlignment::find(std::string_view id) const
{
	for (const auto &c : cameras)
		if (c.camera == id)
			return &c;
	return nullptr;
}

CameraAlignment *TakeAlignment::find(std::string_view id)
{
	for (auto &c : cameras)
		if (c.camera == id)
			return &c;
	return nullptr;
}

bool deviceClockShared(const TakeCamera &camera)
{
	return camera.backend == "virtual" || camera.backend == "v4l2" ||
	       camera.backend == "libcamera";
}

std::int64_t alignmentTimestampNs(const TakeCamera &camera, const JournalRecord &record)
{
	return deviceClockShared(camera) ? record.deviceNs : record.hostNs;
}

TakeAlignment timestampAlignment(const TakeReader &take)
{
	const auto &cameras = take.manifest().cameras;
	std::vector<std::int64_t> first(cameras.size(), 0);
	std::vector<bool> has(cameras.size(), false);
	std::int64_t earliest = std::numeric_limits<std::int64_t>::max();
	for (std::size_t c = 0; c < cameras.size(); ++c) {
		for (const auto &r : take.journal(c))
			if (r.kind == JournalKind::Frame) {
				// Imported files each count time on a clock of their own,
				// which says nothing about the others': every one starts at
				// 0 until audio or visual alignment relates them.
				first[c] = cameras[c].backend == "import"
				                   ? 0
				                   : alignmentTimestampNs(cameras[c], r);
				has[c] = true;
				break;
			}
		if (has[c])
			earliest = std::min(earliest, first[c]);
	}
	TakeAlignment alignment;
	for (std::size_t c = 0; c < cameras.size(); ++c)
		if (has[c])
			alignment.cameras.push_back(CameraAlignment {
			        cameras[c].id, static_cast<double>(first[c] - earliest) * 1e-9,
			        AlignmentMethod::Timestamps, 1.0 });
	return alignment;
}

fs::path alignmentPath(const fs::path &takeDir)
{
	return takeDir / "alignment.json";
}

Result<TakeAlignment> loadAlignment(const TakeReader &take, const fs::path &takeDir)
{
	TakeAlignment alignment = timestampAlignment(take);
	const fs::path path = alignmentPath(takeDir);
	std::error_code ec;
	if (!fs::exists(path, ec))
		return alignment;
	bool ok = false;
	const std::string text = internal::readText(path, ok);
	if (!ok)
		return makeError(ErrorCode::IoError, path.string() + ": cannot read");
	try {
		const json j = json::parse(text);
		// "format" is written by saveAlignment(); a hand-written file may
		// leave it out, but another kind of file (a manifest, a shot) is refused.
		if (!j.is_object() ||
		    (j.contains("format") && j["format"] != "timeslice-alignment"))
			return makeError(ErrorCode::InvalidData,
			                 path.string() +
			                         ": not a Timeslice alignment file (no \"format\": "
			                         "\"timeslice-alignment\")");
		const int version = j.at("version").get<int>();
		if (version != TakeAlignment::kVersion)
			return makeError(ErrorCode::InvalidData,
			                 path.string() + ": alignment version " +
			                         std::to_string(version) +
			                         " is not supported (this build reads 1)");
		for (const auto &entry : j.at("cameras")) {
			const std::string id = entry.at("id").get<std::string>();
			CameraAlignment *target = alignment.find(id);
			if (!target) {
				if (!take.cameraIndex(id))
					return makeError(ErrorCode::InvalidData,
					                 path.string() + ": camera '" + id +
					                         "' is not in the take");
				continue; // A camera without frames has no place on the clock.
			}
			const double offsetMs = entry.at("offset_ms").get<double>();
			auto method = parseAlignmentMethod(entry.at("method").get<std::string>());
			if (!method)
				return makeError(ErrorCode::InvalidData,
				                 path.string() + ": " + method.error().message);
			const double confidence = entry.value("confidence", 1.0);
			if (!std::isfinite(offsetMs) || !(confidence >= 0 && confidence <= 1))
				return makeError(ErrorCode::InvalidData,
				                 path.string() + ": camera '" + id +
				                         "': offset or confidence out of range");
			if (entry.contains("position"))
				target->position = entry.at("position").get<double>();
			target->offsetS = offsetMs * 1e-3;
			target->method = *method;
			target->confidence = confidence;
		}
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": not valid alignment JSON (" + e.what() + ")");
	}
	return alignment;
}

Result<void> saveAlignment(const fs::path &takeDir, const TakeAlignment &alignment)
{
	json cameras = json::array();
	for (const auto &c : alignment.cameras) {
		json entry { { "id", c.camera },
			     { "offset_ms", c.offsetS * 1e3 },
			     { "method", std::string(alignmentMethodName(c.method)) },
			     { "confidence", c.confidence } };
		if (c.position)
			entry["position"] = *c.position;
		cameras.push_back(entry);
	}
	const json j { { "format", "timeslice-alignment" },
		       { "version", TakeAlignment::kVersion },
		       { "clock",
		         "t = (device timestamp - first device timestamp) + offset, per camera" },
		       { "cameras", cameras } };
	return internal::writeTextAtomic(alignmentPath(takeDir), j.dump(2) + "\n");
}

} // namespace timeslice::core
