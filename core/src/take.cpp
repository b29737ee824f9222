// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/take.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "ffv1_codec.h"
#include "io_internal.h"

namespace timeslice::core {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::array<char, 8> kJournalMagic = { 'T', 'S', 'J', 'O', 'U', 'R', 'N', '1' };
constexpr std::size_t kJournalHeaderSize = 16;
constexpr std::size_t kRecordSize = 48;
constexpr std::uint32_t kRecordMarker = 0x4a52'5354; // "TSRJ" little-endian

std::uint32_t fnv1a(const std::uint8_t *data, std::size_t size)
{
	std::uint32_t h = 2166136261u;
	for (std::size_t i = 0; i < size; ++i) {
		h ^= data[i];
		h *= 16777619u;
	}
	return h;
}

template <typename T> void put(std::uint8_t *dst, T value)
{
	std::memcpy(dst, &value, sizeof(T));
}
template <typename T> T get(const std::uint8_t *src)
{
	T value;
	std::memcpy(&value, src, sizeof(T));
	return value;
}

std::array<std::uint8_t, kRecordSize> encodeRecord(const JournalRecord &r)
{
	std::array<std::uint8_t, kRecordSize> b {};
	put<std::uint32_t>(b.data(), static_cast<std::uint32_t>(r.kind));
	put<std::uint32_t>(b.data() + 4, r.size);
	put<std::uint64_t>(b.data() + 8, r.sequence);
	put<std::int64_t>(b.data() + 16, r.deviceNs);
	put<std::int64_t>(b.data() + 24, r.hostNs);
	put<std::uint64_t>(b.data() + 32, r.offset);
	put<std::uint32_t>(b.data() + 40, fnv1a(b.data(), 40));
	put<std::uint32_t>(b.data() + 44, kRecordMarker);
	return b;
}

bool decodeRecord(const std::uint8_t *b, JournalRecord &r)
{
	if (get<std::uint32_t>(b + 44) != kRecordMarker ||
	    get<std::uint32_t>(b + 40) != fnv1a(b, 40))
		return false;
	const auto kind = get<std::uint32_t>(b);
	if (kind < 1 || kind > 3)
		return false;
	r.kind = static_cast<JournalKind>(kind);
	r.size = get<std::uint32_t>(b + 4);
	r.sequence = get<std::uint64_t>(b + 8);
	r.deviceNs = get<std::int64_t>(b + 16);
	r.hostNs = get<std::int64_t>(b + 24);
	r.offset = get<std::uint64_t>(b + 32);
	return true;
}

std::string errnoText(int err)
{
	return std::system_category().message(err);
}

/// Writes all of \p size bytes, retrying short writes and EINTR.
bool writeAll(int fd, const std::uint8_t *data, std::size_t size, int &err)
{
	while (size > 0) {
		const ssize_t n = ::write(fd, data, size);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			err = errno;
			return false;
		}
		data += n;
		size -= static_cast<std::size_t>(n);
	}
	return true;
}

bool validId(const std::string &id)
{
	if (id.empty() || id == "." || id == ".." || id.size() > 64)
		return false;
	return std::all_of(id.begin(), id.end(), [](unsigned char c) {
		return std::isalnum(c) || c == '_' || c == '-' || c == '.';
	});
}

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
	if (c.width <= 0 || c.height <= 0)
		throw std::runtime_error("camera " + c.id + " has size " + std::to_string(c.width) +
		                         "x" + std::to_string(c.height));
	return c;
}

bool sameStats(const TakeCamera &a, const TakeCamera &b)
{
	return a.frames == b.frames && a.dropped == b.dropped && a.sequenceGaps == b.sequenceGaps &&
	       a.lost == b.lost && a.firstSequence == b.firstSequence &&
	       a.lastSequence == b.lastSequence && a.lastHostNs == b.lastHostNs &&
	       a.gaps.size() == b.gaps.size();
}

/// Reads a whole journal; \p validBytes is the length of its valid prefix.
Result<std::vector<JournalRecord>> readJournal(const fs::path &path, std::size_t frameSize,
                                               std::uintmax_t &validBytes,
                                               std::uintmax_t &fileBytes)
{
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return makeError(fs::exists(path) ? ErrorCode::IoError : ErrorCode::NotFound,
		                 path.string() + ": cannot open frame journal");
	std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
	                                std::istreambuf_iterator<char>());
	fileBytes = bytes.size();
	if (bytes.size() < kJournalHeaderSize ||
	    std::memcmp(bytes.data(), kJournalMagic.data(), kJournalMagic.size()) != 0)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": not a Timeslice frame journal (bad header)");
	const auto recordSize = get<std::uint32_t>(bytes.data() + 8);
	const auto storedFrameSize = get<std::uint32_t>(bytes.data() + 12);
	if (recordSize != kRecordSize)
		return makeError(ErrorCode::InvalidData, path.string() + ": journal record size " +
		                                                 std::to_string(recordSize) +
		                                                 ", expected " +
		                                                 std::to_string(kRecordSize));
	if (storedFrameSize != frameSize)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": journal says frames of " +
		                         std::to_string(storedFrameSize) +
		                         " bytes, the manifest's format and size give " +
		                         std::to_string(frameSize));
	std::vector<JournalRecord> records;
	std::size_t pos = kJournalHeaderSize;
	while (pos + kRecordSize <= bytes.size()) {
		JournalRecord r;
		// A record that does not check out is where a killed writer stopped:
		// it and anything after it are not acknowledged.
		if (!decodeRecord(bytes.data() + pos, r))
			break;
		records.push_back(r);
		pos += kRecordSize;
	}
	validBytes = pos;
	return records;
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
		if (m.version != TakeManifest::kVersion)
			return makeError(ErrorCode::InvalidData,
			                 source + ": take manifest version " +
			                         std::to_string(m.version) +
			                         " is not supported (this build reads version " +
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
		for (const auto &c : j.at("cameras"))
			m.cameras.push_back(cameraFromJson(c));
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

TakeCameraWriter::TakeCameraWriter(int framesFd, int journalFd, std::size_t frameSize)
    : framesFd_(framesFd), journalFd_(journalFd), frameSize_(frameSize)
{}

TakeCameraWriter::~TakeCameraWriter()
{
	if (framesFd_ >= 0)
		::close(framesFd_);
	if (journalFd_ >= 0)
		::close(journalFd_);
}

Result<void> TakeCameraWriter::appendRecord(const JournalRecord &record)
{
	const auto bytes = encodeRecord(record);
	int err = 0;
	if (!writeAll(journalFd_, bytes.data(), bytes.size(), err))
		return makeError(ErrorCode::IoError, journalPath_ +
		                                             ": cannot write journal record (" +
		                                             errnoText(err) + ")");
	return {};
}

Result<JournalRecord> TakeCameraWriter::writeFrame(std::uint64_t sequence, std::int64_t deviceNs,
                                                   std::int64_t hostNs, const std::uint8_t *data,
                                                   std::size_t size)
{
	if (size != frameSize_)
		return makeError(ErrorCode::InvalidArgument,
		                 journalPath_ + ": frame of " + std::to_string(size) +
		                         " bytes, the camera's frames have " +
		                         std::to_string(frameSize_));
	if (encoder_) {
		if (auto ok = encoder_->encode(data, packet_); !ok)
			return makeError(ok.error().code, framesPath_ + ": frame " +
			                                          std::to_string(sequence) + ": " +
			                                          ok.error().message);
		data = packet_.data();
		size = packet_.size();
	}
	int err = 0;
	if (!writeAll(framesFd_, data, size, err)) {
		// Put the file back to its last whole frame so later frames stay at
		// their journalled offsets.
		if (::ftruncate(framesFd_, static_cast<off_t>(offset_)) == 0)
			::lseek(framesFd_, static_cast<off_t>(offset_), SEEK_SET);
		return makeError(ErrorCode::IoError,
		                 framesPath_ + ": cannot write frame (" + errnoText(err) + ")");
	}
	JournalRecord r { JournalKind::Frame,
		          sequence,
		          deviceNs,
		          hostNs,
		          offset_,
		          static_cast<std::uint32_t>(size) };
	offset_ += size;
	if (auto ok = appendRecord(r); !ok)
		return std::unexpected(ok.error());
	return r;
}

Result<void> TakeCameraWriter::recordDropped(std::uint64_t sequence, std::int64_t deviceNs,
                                             std::int64_t hostNs)
{
	return appendRecord(
	        JournalRecord { JournalKind::Dropped, sequence, deviceNs, hostNs, 0, 0 });
}

Result<void> TakeCameraWriter::recordLost(std::int64_t hostNs)
{
	return appendRecord(JournalRecord { JournalKind::Lost, 0, 0, hostNs, 0, 0 });
}

Result<std::unique_ptr<TakeWriter>> TakeWriter::create(const fs::path &dir,
                                                       const TakeManifest &manifest)
{
	std::error_code ec;
	if (fs::exists(dir, ec))
		return makeError(ErrorCode::InvalidArgument,
		                 dir.string() + ": exists already; a take is never overwritten");
	if (manifest.storage != "raw" && manifest.storage != "ffv1")
		return makeError(ErrorCode::InvalidArgument,
		                 "frame storage '" + manifest.storage + "' is unknown (raw, ffv1)");
	// Open the encoders before creating anything: a build without FFmpeg,
	// or options out of range, leave no folder behind.
	std::vector<std::unique_ptr<internal::Ffv1Encoder>> encoders(manifest.cameras.size());
	if (manifest.storage == "ffv1")
		for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
			const auto &cam = manifest.cameras[i];
			auto encoder = internal::Ffv1Encoder::create(cam.format, cam.width,
			                                             cam.height, manifest.ffv1);
			if (!encoder)
				return makeError(encoder.error().code,
				                 "camera '" + cam.id +
				                         "': " + encoder.error().message);
			encoders[i] = std::move(*encoder);
		}
	for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
		const auto &id = manifest.cameras[i].id;
		if (!validId(id))
			return makeError(
			        ErrorCode::InvalidArgument,
			        "camera id '" + id +
			                "' cannot name a folder (use letters, digits, _ - .)");
		for (std::size_t k = 0; k < i; ++k)
			if (manifest.cameras[k].id == id)
				return makeError(ErrorCode::InvalidArgument,
				                 "two cameras share the id '" + id + "'");
	}
	if (dir.has_parent_path())
		fs::create_directories(dir.parent_path(), ec);
	if (::mkdir(dir.c_str(), 0755) != 0) {
		const int err = errno;
		return makeError(err == EEXIST ? ErrorCode::InvalidArgument : ErrorCode::IoError,
		                 dir.string() + ": cannot create take folder (" + errnoText(err) +
		                         ")");
	}
	auto writer = std::unique_ptr<TakeWriter>(new TakeWriter());
	writer->dir_ = dir;
	for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
		const auto &cam = manifest.cameras[i];
		const fs::path camDir = dir / cam.id;
		if (::mkdir(camDir.c_str(), 0755) != 0)
			return makeError(ErrorCode::IoError, camDir.string() + ": cannot create (" +
			                                             errnoText(errno) + ")");
		const fs::path frames = framesPath(dir, cam.id, manifest.storage);
		const fs::path journal = journalPath(dir, cam.id);
		const int framesFd =
		        ::open(frames.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
		if (framesFd < 0)
			return makeError(ErrorCode::IoError, frames.string() + ": cannot create (" +
			                                             errnoText(errno) + ")");
		const int journalFd = ::open(
		        journal.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
		if (journalFd < 0) {
			const int err = errno;
			::close(framesFd);
			return makeError(ErrorCode::IoError, journal.string() +
			                                             ": cannot create (" +
			                                             errnoText(err) + ")");
		}
		const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
		auto camWriter = std::unique_ptr<TakeCameraWriter>(
		        new TakeCameraWriter(framesFd, journalFd, size));
		camWriter->journalPath_ = journal.string();
		camWriter->framesPath_ = frames.string();
		camWriter->encoder_ = std::move(encoders[i]);
		std::array<std::uint8_t, kJournalHeaderSize> header {};
		std::memcpy(header.data(), kJournalMagic.data(), kJournalMagic.size());
		put<std::uint32_t>(header.data() + 8, static_cast<std::uint32_t>(kRecordSize));
		put<std::uint32_t>(header.data() + 12, static_cast<std::uint32_t>(size));
		int err = 0;
		if (!writeAll(journalFd, header.data(), header.size(), err))
			return makeError(ErrorCode::IoError, journal.string() + ": cannot write (" +
			                                             errnoText(err) + ")");
		writer->cameras_.push_back(std::move(camWriter));
	}
	if (auto ok = writer->writeManifest(manifest); !ok)
		return std::unexpected(ok.error());
	return writer;
}

TakeWriter::~TakeWriter() = default;

Result<void> TakeWriter::writeManifest(const TakeManifest &manifest)
{
	return internal::writeTextAtomic(dir_ / "manifest.json", manifestToJson(manifest));
}

Result<TakeReader> TakeReader::open(const fs::path &dir, OpenOptions options)
{
	std::error_code ec;
	if (!fs::is_directory(dir, ec))
		return makeError(ErrorCode::NotFound, dir.string() + ": no such take folder");
	const fs::path manifestPath = dir / "manifest.json";
	if (!fs::exists(manifestPath, ec))
		return makeError(ErrorCode::NotFound, manifestPath.string() + ": missing; " +
		                                              dir.string() +
		                                              " is not a Timeslice take");
	bool readOk = false;
	const std::string text = internal::readText(manifestPath, readOk);
	if (!readOk)
		return makeError(ErrorCode::IoError, manifestPath.string() + ": cannot read");
	auto manifest = manifestFromJson(text, manifestPath.string());
	if (!manifest)
		return std::unexpected(manifest.error());

	TakeReader reader;
	reader.dir_ = dir;
	reader.manifest_ = std::move(*manifest);
	bool needsRepair = !reader.manifest_.complete && !reader.manifest_.repaired;
	std::vector<std::string> notes;
	for (auto &cam : reader.manifest_.cameras) {
		const fs::path jPath = journalPath(dir, cam.id);
		const fs::path fPath = framesPath(dir, cam.id, reader.manifest_.storage);
		const bool packets = reader.manifest_.storage == "ffv1";
		const std::size_t size = frameBytes(cam.format, cam.width, cam.height);
		std::uintmax_t validBytes = 0, fileBytes = 0;
		auto records = readJournal(jPath, size, validBytes, fileBytes);
		if (!records)
			return std::unexpected(records.error());
		const std::uintmax_t framesBytes = fs::file_size(fPath, ec);
		if (ec)
			return makeError(ErrorCode::InvalidData, fPath.string() +
			                                                 ": missing frame store (" +
			                                                 ec.message() + ")");
		// Keep the records whose frame is wholly on disk; a torn frame is
		// one whose journal record was never written, or whose bytes were cut.
		// FFV1 packets vary in size but follow each other without a hole.
		std::vector<JournalRecord> kept;
		std::uint64_t frameEnd = 0;
		for (const auto &r : *records) {
			if (r.kind == JournalKind::Frame) {
				const bool sizeOk = packets ? r.size > 0 && r.offset == frameEnd
				                            : r.size == size;
				if (!sizeOk || r.offset + r.size > framesBytes)
					break;
				frameEnd = r.offset + r.size;
			}
			kept.push_back(r);
		}
		const bool trimmed = kept.size() != records->size() || validBytes != fileBytes;
		if (trimmed) {
			notes.push_back(cam.id + ": dropped " +
			                std::to_string(records->size() - kept.size()) +
			                " journal record(s) without their frame and " +
			                std::to_string(fileBytes - validBytes) + " torn byte(s)");
			validBytes = kJournalHeaderSize + kept.size() * kRecordSize;
		}
		TakeCamera rebuilt = cam;
		statsFromJournal(kept, rebuilt);
		// A recorder that closed the take counted frames it could no longer
		// journal (after a write error) as dropped: keep that count.
		if (reader.manifest_.complete)
			rebuilt.dropped = std::max(rebuilt.dropped, cam.dropped);
		if (trimmed || !sameStats(rebuilt, cam) || framesBytes > frameEnd)
			needsRepair = true;
		if (options.repair && needsRepair) {
			// Trim what no record acknowledges, so the files agree with the
			// rebuilt manifest and later appends line up.
			if (validBytes < fileBytes &&
			    ::truncate(jPath.c_str(), static_cast<off_t>(validBytes)) != 0)
				return makeError(ErrorCode::IoError,
				                 jPath.string() + ": cannot trim torn records (" +
				                         errnoText(errno) + ")");
			if (framesBytes > frameEnd &&
			    ::truncate(fPath.c_str(), static_cast<off_t>(frameEnd)) != 0)
				return makeError(ErrorCode::IoError,
				                 fPath.string() + ": cannot trim torn frame (" +
				                         errnoText(errno) + ")");
		}
		cam = rebuilt;
		reader.journals_.push_back(std::move(kept));
	}
	if (needsRepair) {
		reader.manifest_.repaired = true;
		if (reader.manifest_.stopReason.empty())
			reader.manifest_.stopReason = "recorder did not close the take";
		std::string note = "manifest rebuilt from the journals";
		for (const auto &n : notes)
			note += "; " + n;
		reader.repairNote_ = note;
		if (options.repair)
			if (auto ok = internal::writeTextAtomic(manifestPath,
			                                        manifestToJson(reader.manifest_));
			    !ok)
				return std::unexpected(ok.error());
	}
	return reader;
}

Result<std::size_t> TakeReader::cameraIndex(std::string_view id) const
{
	std::string known;
	for (std::size_t i = 0; i < manifest_.cameras.size(); ++i) {
		if (manifest_.cameras[i].id == id)
			return i;
		known += (known.empty() ? "" : ", ") + manifest_.cameras[i].id;
	}
	return makeError(ErrorCode::NotFound, dir_.string() + ": no camera '" + std::string(id) +
	                                              "' (cameras: " + known + ")");
}

std::vector<JournalRecord> TakeReader::frames(std::size_t camera) const
{
	std::vector<JournalRecord> out;
	for (const auto &r : journals_[camera])
		if (r.kind == JournalKind::Frame)
			out.push_back(r);
	return out;
}

Result<std::vector<std::uint8_t>> TakeReader::readFrame(std::size_t camera,
                                                        const JournalRecord &record) const
{
	const auto &cam = manifest_.cameras[camera];
	const fs::path path = framesPath(dir_, cam.id, manifest_.storage);
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return makeError(ErrorCode::IoError, path.string() + ": cannot open");
	std::vector<std::uint8_t> data(record.size);
	in.seekg(static_cast<std::streamoff>(record.offset));
	if (!in.read(reinterpret_cast<char *>(data.data()),
	             static_cast<std::streamsize>(data.size())))
		return makeError(ErrorCode::IoError, path.string() + ": cannot read frame " +
		                                             std::to_string(record.sequence) +
		                                             " at byte " +
		                                             std::to_string(record.offset));
	if (manifest_.storage != "ffv1")
		return data;
	std::vector<std::uint8_t> frame(frameBytes(cam.format, cam.width, cam.height));
	if (auto ok = internal::ffv1Decode(cam.format, cam.width, cam.height, data.data(),
	                                   data.size(), frame.data());
	    !ok)
		return makeError(ok.error().code,
		                 path.string() + ": frame " + std::to_string(record.sequence) +
		                         " at byte " + std::to_string(record.offset) + ": " +
		                         ok.error().message);
	return frame;
}

Result<cv::Mat> TakeReader::readFrameMat(std::size_t camera, const JournalRecord &record) const
{
	auto data = readFrame(camera, record);
	if (!data)
		return std::unexpected(data.error());
	const auto &cam = manifest_.cameras[camera];
	return frameMat(cam.format, cam.width, cam.height, data->data()).clone();
}

} // namespace timeslice::core
