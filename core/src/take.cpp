// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/take.h"

#include <algorithm>
#include <cctype>
#include <exception>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "ffv1_codec.h"
#include "take_journal.h"

namespace timeslice::core {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json gapToJson(const TakeGap &g)
{
	return json { { "after_sequence", g.afterSequence },
		      { "missing", g.missing },
		      { "host_ns", g.hostNs },
		      { "reason", g.reason } };
}

json cameraToJson(const TakeCamera &c)
{
	json gaps = json::array();
	for (const auto &g : c.gaps)
		gaps.push_back(gapToJson(g));
	json j { { "id", c.id },
		 { "backend", c.backend },
		 { "device", c.device },
		 { "format", std::string(pixelFormatName(c.format)) },
		 { "width", c.width },
		 { "height", c.height },
		 { "rate", c.rate },
		 { "position", c.position },
		 { "frames", c.frames },
		 { "dropped", c.dropped },
		 { "sequence_gaps", c.sequenceGaps },
		 { "first_sequence", c.firstSequence },
		 { "last_sequence", c.lastSequence },
		 { "first_device_ns", c.firstDeviceNs },
		 { "last_device_ns", c.lastDeviceNs },
		 { "first_host_ns", c.firstHostNs },
		 { "last_host_ns", c.lastHostNs },
		 { "lost", c.lost },
		 { "gaps", gaps } };
	if (c.positionY)
		j["position_y"] = *c.positionY;
	if (!c.positionGiven)
		j["position_given"] = false;
	if (c.exposureUs > 0)
		j["exposure_us"] = c.exposureUs;
	if (c.audioStartNs != 0)
		j["audio_start_ns"] = c.audioStartNs;
	return j;
}

/// The FFV1 frame store's codec parameters (manifest "codec").
json codecToJson(const TakeManifest &m)
{
	return json { { "name", "ffv1" },
		      { "version", m.ffv1.version },
		      { "context_model", m.ffv1.contextModel },
		      { "coder", m.ffv1.coder },
		      { "slices", 1 },
		      { "gop_size", 1 },
		      { "pixel_formats", "mono8 as gray, bayer_rggb8 as gray in colour planes, "
		                         "bgr8 as bgr0" },
		      { "bayer_layout", "planes" } };
}

TakeCamera cameraFromJson(const json &j)
{
	TakeCamera c;
	c.id = j.at("id").get<std::string>();
	c.backend = j.at("backend").get<std::string>();
	c.device = j.value("device", std::string {});
	auto format = parsePixelFormat(j.at("format").get<std::string>());
	if (!format)
		throw std::runtime_error(format.error().message);
	c.format = *format;
	c.width = j.at("width").get<int>();
	c.height = j.at("height").get<int>();
	c.rate = j.value("rate", 0.0);
	c.position = j.value("position", 0.0);
	if (j.contains("position_y"))
		c.positionY = j.at("position_y").get<double>();
	c.positionGiven = j.value("position_given", true);
	c.exposureUs = j.value("exposure_us", 0.0);
	c.audioStartNs = j.value("audio_start_ns", std::int64_t { 0 });
	c.frames = j.value("frames", std::uint64_t { 0 });
	c.dropped = j.value("dropped", std::uint64_t { 0 });
	c.sequenceGaps = j.value("sequence_gaps", std::uint64_t { 0 });
	c.firstSequence = j.value("first_sequence", std::uint64_t { 0 });
	c.lastSequence = j.value("last_sequence", std::uint64_t { 0 });
	c.firstDeviceNs = j.value("first_device_ns", std::int64_t { 0 });
	c.lastDeviceNs = j.value("last_device_ns", std::int64_t { 0 });
	c.firstHostNs = j.value("first_host_ns", std::int64_t { 0 });
	c.lastHostNs = j.value("last_host_ns", std::int64_t { 0 });
	c.lost = j.value("lost", false);
	if (j.contains("gaps"))
		for (const auto &g : j.at("gaps"))
			c.gaps.push_back(TakeGap { g.at("after_sequence").get<std::uint64_t>(),
			                           g.at("missing").get<std::uint64_t>(),
			                           g.value("host_ns", std::int64_t { 0 }),
			                           g.value("reason", std::string {}) });
	if (!internal::validCameraId(c.id))
		throw std::runtime_error("camera id '" + c.id +
		                         "' does not name a folder inside the take (letters, "
		                         "digits, _ - . only)");
	if (c.width <= 0 || c.height <= 0 || c.width > internal::kMaxFrameSide ||
	    c.height > internal::kMaxFrameSide)
		throw std::runtime_error("camera " + c.id + " has size " + std::to_string(c.width) +
		                         "x" + std::to_string(c.height) + " (1.." +
		                         std::to_string(internal::kMaxFrameSide) + " per side)");
	return c;
}

} // namespace

std::string_view pixelFormatName(PixelFormat format)
{
	switch (format) {
	case PixelFormat::Mono8:
		return "mono8";
	case PixelFormat::Bgr8:
		return "bgr8";
	case PixelFormat::BayerRggb8:
		return "bayer_rggb8";
	}
	return "unknown";
}

Result<PixelFormat> parsePixelFormat(std::string_view name)
{
	std::string lower(name);
	std::transform(lower.begin(), lower.end(), lower.begin(),
	               [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
	if (lower == "mono8" || lower == "gray8" || lower == "grey8")
		return PixelFormat::Mono8;
	if (lower == "bgr8")
		return PixelFormat::Bgr8;
	if (lower == "bayer_rggb8" || lower == "bayerrg8" || lower == "bayer_rg8")
		return PixelFormat::BayerRggb8;
	return makeError(ErrorCode::InvalidArgument, "unknown pixel format '" + std::string(name) +
	                                                     "' (known: mono8, bgr8, bayer_rggb8)");
}

std::size_t frameBytes(PixelFormat format, int width, int height)
{
	const std::size_t pixels =
	        static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
	return format == PixelFormat::Bgr8 ? pixels * 3 : pixels;
}

cv::Mat frameMat(PixelFormat format, int width, int height, const std::uint8_t *data)
{
	const int type = format == PixelFormat::Bgr8 ? CV_8UC3 : CV_8UC1;
	return cv::Mat(height, width, type, const_cast<std::uint8_t *>(data));
}

cv::Mat frameToBgr(PixelFormat format, const cv::Mat &raw)
{
	cv::Mat bgr;
	switch (format) {
	case PixelFormat::Bgr8:
		bgr = raw.clone();
		break;
	case PixelFormat::Mono8:
		cv::cvtColor(raw, bgr, cv::COLOR_GRAY2BGR);
		break;
	case PixelFormat::BayerRggb8:
		// OpenCV names Bayer patterns by the second row's second and third
		// pixels: RGGB (R G / G B) is its "BG".
		cv::cvtColor(raw, bgr, cv::COLOR_BayerBG2BGR);
		break;
	}
	return bgr;
}

std::string manifestToJson(const TakeManifest &m)
{
	json cameras = json::array();
	for (const auto &c : m.cameras)
		cameras.push_back(cameraToJson(c));
	json j { { "format", "timeslice-take" },
		 { "version", m.version },
		 { "name", m.name },
		 { "start_time_utc", m.startTimeUtc },
		 { "start_host_ns", m.startHostNs },
		 { "storage", m.storage },
		 { "rig_file", m.rigFile },
		 { "rig_snapshot", m.rigSnapshot },
		 { "complete", m.complete },
		 { "repaired", m.repaired },
		 { "stop_reason", m.stopReason },
		 { "cameras", cameras } };
	if (m.syncIntervalMs >= 0)
		j["sync_interval_ms"] = m.syncIntervalMs;
	if (!m.errors.empty())
		j["errors"] = m.errors;
	if (m.storage == "ffv1")
		j["codec"] = codecToJson(m);
	if (!m.slate.empty())
		j["slate"] = json { { "version", TakeSlate::kVersion },
			            { "scene", m.slate.scene },
			            { "shot", m.slate.shot },
			            { "take", m.slate.take },
			            { "notes", m.slate.notes } };
	return j.dump(2) + "\n";
}

Result<TakeManifest> manifestFromJson(const std::string &text, const std::string &source)
{
	try {
		const json j = json::parse(text);
		if (!j.is_object() || j.value("format", std::string {}) != "timeslice-take")
			return makeError(ErrorCode::InvalidData,
			                 source + ": not a Timeslice take manifest (no \"format\": "
			                          "\"timeslice-take\")");
		TakeManifest m;
		m.version = j.at("version").get<int>();
		if (m.version < 1 || m.version > TakeManifest::kVersion)
			return makeError(
			        ErrorCode::InvalidData,
			        source + ": take manifest version " + std::to_string(m.version) +
			                " is not supported (this build reads versions 1 to " +
			                std::to_string(TakeManifest::kVersion) + ")");
		m.name = j.value("name", std::string {});
		m.startTimeUtc = j.value("start_time_utc", std::string {});
		m.startHostNs = j.value("start_host_ns", std::int64_t { 0 });
		m.storage = j.value("storage", std::string { "raw" });
		m.rigFile = j.value("rig_file", std::string {});
		m.rigSnapshot = j.value("rig_snapshot", std::string {});
		m.complete = j.value("complete", false);
		m.repaired = j.value("repaired", false);
		m.stopReason = j.value("stop_reason", std::string {});
		m.syncIntervalMs = j.value("sync_interval_ms", -1);
		if (const auto it = j.find("errors"); it != j.end())
			m.errors = it->get<std::vector<std::string>>();
		if (const auto it = j.find("slate"); it != j.end() && !it->is_null()) {
			const json &s = *it;
			if (const int v = s.value("version", 0); v != TakeSlate::kVersion)
				return makeError(
				        ErrorCode::InvalidData,
				        source + ": take slate version " + std::to_string(v) +
				                " is not supported (this build reads version " +
				                std::to_string(TakeSlate::kVersion) + ")");
			m.slate.scene = s.value("scene", std::string {});
			m.slate.shot = s.value("shot", std::string {});
			m.slate.take = s.value("take", 0);
			m.slate.notes = s.value("notes", std::string {});
		}
		std::set<std::string> ids;
		for (const auto &c : j.at("cameras")) {
			m.cameras.push_back(cameraFromJson(c));
			if (!ids.insert(m.cameras.back().id).second)
				throw std::runtime_error("two cameras share the id '" +
				                         m.cameras.back().id + "'");
		}
		if (m.storage == "ffv1") {
			if (const auto &c = j.value("codec", json {}); c.is_object()) {
				m.ffv1.version = c.value("version", m.ffv1.version);
				m.ffv1.contextModel = c.value("context_model", m.ffv1.contextModel);
				m.ffv1.coder = c.value("coder", m.ffv1.coder);
				if (const auto layout =
				            c.value("bayer_layout", std::string { "planes" });
				    layout != "planes")
					return makeError(
					        ErrorCode::Unsupported,
					        source + ": FFV1 Bayer layout '" + layout +
					                "' is not readable by this build (planes)");
			}
			if (!internal::ffv1Available())
				return makeError(
				        ErrorCode::Unsupported,
				        source + ": frame storage 'ffv1' needs FFmpeg's "
				                 "libavcodec, which this build does not have");
		} else if (m.storage != "raw") {
			return makeError(ErrorCode::Unsupported,
			                 source + ": frame storage '" + m.storage +
			                         "' is not readable by this build (raw, ffv1)");
		}
		return m;
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData, source + ": corrupt take manifest (" +
		                                                 std::string(e.what()) + ")");
	}
}

fs::path journalPath(const fs::path &dir, std::string_view id)
{
	return dir / std::string(id) / "journal.tsj";
}

fs::path framesPath(const fs::path &dir, std::string_view id, std::string_view storage)
{
	return dir / std::string(id) / (storage == "ffv1" ? "frames.ffv1" : "frames.raw");
}

bool ffv1StorageAvailable()
{
	return internal::ffv1Available();
}

void statsFromJournal(const std::vector<JournalRecord> &records, TakeCamera &c)
{
	std::string lostReason = "lost";
	for (const auto &g : c.gaps)
		if (g.reason.starts_with("lost"))
			lostReason = g.reason;
	c.frames = c.dropped = c.sequenceGaps = 0;
	c.firstSequence = c.lastSequence = 0;
	c.firstDeviceNs = c.lastDeviceNs = c.firstHostNs = c.lastHostNs = 0;
	c.lost = false;
	c.gaps.clear();
	bool any = false;
	std::uint64_t last = 0;
	for (const auto &r : records) {
		if (r.kind == JournalKind::Lost) {
			c.lost = true;
			c.gaps.push_back(TakeGap { last, 0, r.hostNs, lostReason });
			continue;
		}
		if (any && r.sequence > last + 1) {
			c.sequenceGaps += r.sequence - last - 1;
			c.gaps.push_back(
			        TakeGap { last, r.sequence - last - 1, r.hostNs, "sequence" });
		}
		if (r.kind == JournalKind::Dropped) {
			++c.dropped;
		} else {
			if (c.frames == 0) {
				c.firstSequence = r.sequence;
				c.firstDeviceNs = r.deviceNs;
				c.firstHostNs = r.hostNs;
			}
			++c.frames;
			c.lastSequence = r.sequence;
			c.lastDeviceNs = r.deviceNs;
			c.lastHostNs = r.hostNs;
		}
		any = true;
		last = std::max(last, r.sequence);
	}
}

} // namespace timeslice::core
