// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice import FILES... --out TAKE and timeslice import --stills
// PATTERN --out TAKE: footage that timeslice record did not make, turned
// into a take.
//
// Video files are decoded by the file capture backend (unpaced, so it waits
// for the writer) and written through TakeWriter directly: an import is not
// live, every frame is kept and nothing is journalled as dropped. A frame's
// device timestamp is its presentation time on the file's own clock in
// nanoseconds (the first frame's may be non-zero and is kept as it is), and
// its host timestamp is the same value: the frames never reached this host
// live, so there is no arrival time to record, and a reader that aligns
// cameras on host time then sees each file's own clock. The file's sound is
// kept as <id>/audio.wav, written as the recorder writes a file camera's,
// and where its first sample lies on the frames' clock goes into the
// manifest (TakeCamera::audioStartNs: the WAV cannot say).
//
// Still images (a numbered sequence, one camera each, one instant) become
// one frame per camera at timestamp 0, placed by their index or by an angles
// file.
//
// The take is written into TAKE.partial-<pid> and renamed to TAKE (never
// replacing anything) once complete; on any error or Ctrl-C the partial
// folder is removed, so no take is left behind as if it were good.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/capture/recorder.h"
#include "timeslice/capture/source.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/take.h"

#ifdef TS_HAVE_FFMPEG
extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
#include <libavutil/mathematics.h>
}

#include "timeslice/core/internal/libav.h"
#endif

namespace timeslice::app {

namespace {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;
using core::Result;

volatile std::sig_atomic_t gInterrupted = 0;

void onInterrupt(int)
{
	gInterrupted = 1;
}

/// Catches Ctrl-C and SIGTERM while it lives, so the partial take is removed.
class InterruptGuard
{
public:
	InterruptGuard()
	{
		gInterrupted = 0;
		std::signal(SIGINT, onInterrupt);
		std::signal(SIGTERM, onInterrupt);
	}
	~InterruptGuard()
	{
		std::signal(SIGINT, SIG_DFL);
		std::signal(SIGTERM, SIG_DFL);
	}
	InterruptGuard(const InterruptGuard &) = delete;
	InterruptGuard &operator=(const InterruptGuard &) = delete;
};

struct ImportArgs {
	std::vector<std::string> files;
	std::string stills;
	std::string out;
	std::vector<std::string> ids;
	std::vector<double> positions;
	std::vector<double> anglesDeg;
	std::string anglesFile;
	std::optional<long long> first; ///< --first, when given.
	std::string codec = "raw";
	std::string format = "bgr8";
	std::uint64_t maxFrames = 0;
	bool quiet = false;
};

std::string utcNow()
{
	const std::time_t now = std::time(nullptr);
	std::tm tm {};
	::gmtime_r(&now, &tm);
	char text[32];
	std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &tm);
	return text;
}

std::string number(double value)
{
	char text[64];
	const auto end = std::to_chars(text, text + sizeof(text), value).ptr;
	return std::string(text, end);
}

std::string sizeText(int width, int height)
{
	return std::to_string(width) + "x" + std::to_string(height);
}

/// A YAML double-quoted scalar.
std::string yamlQuoted(const std::string &text)
{
	std::string out = "\"";
	for (const unsigned char c : text) {
		if (c == '"' || c == '\\') {
			out += '\\';
			out += static_cast<char>(c);
		} else if (c < 0x20 || c == 0x7f) {
			char escape[8];
			std::snprintf(escape, sizeof(escape), "\\x%02x", c);
			out += escape;
		} else {
			out += static_cast<char>(c);
		}
	}
	return out + "\"";
}

/// A camera id from a file name: its stem, with every character a take
/// folder name cannot hold replaced by '_' (see TakeWriter::create), and
/// made unique among \p used by a "-2", "-3", ... suffix.
std::string plainUniqueId(const fs::path &file, std::size_t index, std::set<std::string> &used)
{
	std::string id = file.stem().string();
	for (char &c : id)
		if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
		      c == '.'))
			c = '_';
	id = id.substr(0, 56);
	if (id.empty() || id == "." || id == "..")
		id = "cam" + std::to_string(index);
	std::string unique = id;
	for (int n = 2; used.contains(unique); ++n)
		unique = id + "-" + std::to_string(n);
	used.insert(unique);
	return unique;
}

/// Where one view was taken, as an angles file says.
struct ViewAngle {
	double angleDeg = 0; ///< Place on the ring: Middlebury's longitude, or the angle.
	std::optional<double> latitudeDeg; ///< Middlebury's latitude, where the file has one.
};

bool parseNumber(const std::string &text, double &value)
{
	const char *end = text.data() + text.size();
	const auto [ptr, ec] = std::from_chars(text.data(), end, value);
	return ec == std::errc() && ptr == end && std::isfinite(value);
}

/// Reads an angles file keyed by image file name: Middlebury multi-view's
/// "latitude longitude image" lines (templeR_ang.txt; the angle is the
/// longitude), or "image angle_deg" lines. The first line says which; '#'
/// starts a comment line.
/// \todo evaluation.cpp's readRingAngles reads the Middlebury form too; one
/// shared reader should serve both.
Result<std::map<std::string, ViewAngle>> readViewAngles(const fs::path &file)
{
	std::error_code ec;
	if (!fs::exists(file, ec))
		return makeError(ErrorCode::NotFound, file.string() + ": no such angles file");
	std::ifstream in(file);
	if (!in)
		return makeError(ErrorCode::IoError, file.string() + ": cannot read");
	std::map<std::string, ViewAngle> angles;
	std::map<std::string, int> lineOf;
	int columns = 0; // 3: Middlebury, 2: plain
	std::string line;
	for (int n = 1; std::getline(in, line); ++n) {
		std::istringstream fields(line);
		std::vector<std::string> words;
		for (std::string w; fields >> w;)
			words.push_back(w);
		if (words.empty() || words[0].starts_with('#'))
			continue;
		const std::string where = file.string() + ":" + std::to_string(n) + ": ";
		if (columns == 0)
			columns = static_cast<int>(words.size());
		ViewAngle angle;
		std::string image;
		double lat = 0;
		if (columns == 3 && words.size() == 3 && parseNumber(words[0], lat) &&
		    parseNumber(words[1], angle.angleDeg)) {
			angle.latitudeDeg = lat;
			image = words[2];
		} else if (columns == 2 && words.size() == 2 &&
		           parseNumber(words[1], angle.angleDeg)) {
			image = words[0];
		} else {
			return makeError(
			        ErrorCode::InvalidData,
			        where + (columns == 3 || columns == 2
			                         ? std::string("expected \"") +
			                                   (columns == 3 ? "latitude longitude "
			                                                   "image"
			                                                 : "image angle_deg") +
			                                   "\" like the first line"
			                         : "expected \"latitude longitude image\" "
			                           "(Middlebury) or \"image angle_deg\""));
		}
		image = fs::path(image).filename().string();
		if (auto it = lineOf.find(image); it != lineOf.end())
			return makeError(ErrorCode::InvalidData,
			                 where + image + " is listed twice (first at line " +
			                         std::to_string(it->second) + ")");
		lineOf[image] = n;
		angles[image] = angle;
	}
	if (angles.empty())
		return makeError(ErrorCode::InvalidData, file.string() + ": lists no image");
	return angles;
}

/// A printf pattern with one integer conversion (%d, %4d, %04d; %% is a
/// literal %) in its file name.
struct NumberPattern {
	fs::path folder; ///< As the pattern names it (empty: the current folder).
	std::string prefix, suffix;
	int width = 0;
	bool zeros = false;

	std::string name(long long n) const
	{
		std::string digits = std::to_string(n);
		if (static_cast<int>(digits.size()) < width)
			digits.insert(0, static_cast<std::size_t>(width) - digits.size(),
			              zeros ? '0' : ' ');
		return prefix + digits + suffix;
	}
	fs::path path(long long n) const { return folder / name(n); }
};

Result<NumberPattern> parsePattern(const std::string &pattern)
{
	const fs::path path(pattern);
	const std::string folder = path.parent_path().string();
	const std::string file = path.filename().string();
	auto bad = [&](const std::string &why) {
		return makeError(ErrorCode::InvalidArgument,
		                 "--stills '" + pattern + "': " + why +
		                         " (expected one number conversion in the file name, "
		                         "e.g. 'views/view%04d.png')");
	};
	if (folder.find('%') != std::string::npos)
		return bad("the folder holds a '%'");
	NumberPattern p;
	p.folder = folder;
	bool found = false;
	for (std::size_t i = 0; i < file.size(); ++i) {
		std::string &part = found ? p.suffix : p.prefix;
		if (file[i] != '%') {
			part += file[i];
			continue;
		}
		if (i + 1 < file.size() && file[i + 1] == '%') {
			part += '%';
			++i;
			continue;
		}
		if (found)
			return bad("more than one conversion");
		std::size_t k = i + 1;
		if (k < file.size() && file[k] == '0') {
			p.zeros = true;
			++k;
		}
		while (k < file.size() && std::isdigit(static_cast<unsigned char>(file[k]))) {
			p.width = p.width * 10 + (file[k] - '0');
			if (p.width > 32)
				return bad("the width is too large");
			++k;
		}
		if (k >= file.size() || (file[k] != 'd' && file[k] != 'i' && file[k] != 'u'))
			return bad("'%" + file.substr(i + 1, k - i) +
			           "' is not an integer conversion");
		found = true;
		i = k;
	}
	if (!found)
		return bad("no number conversion");
	return p;
}

/// The existing numbered images: from \p first, or the lowest number found,
/// up to the first missing one.
Result<std::vector<fs::path>> expandPattern(const NumberPattern &p, const std::string &pattern,
                                            std::optional<long long> first)
{
	std::error_code ec;
	const fs::path folder = p.folder.empty() ? fs::path(".") : p.folder;
	if (!fs::is_directory(folder, ec))
		return makeError(ErrorCode::NotFound,
		                 "--stills '" + pattern + "': no folder " + folder.string());
	long long start = 0;
	if (first) {
		start = *first;
		if (!fs::exists(p.path(start), ec))
			return makeError(ErrorCode::NotFound,
			                 "--stills '" + pattern + "': " + p.path(start).string() +
			                         " (--first " + std::to_string(start) +
			                         ") does not exist");
	} else {
		std::optional<long long> lowest;
		for (const auto &entry : fs::directory_iterator(folder, ec)) {
			const std::string name = entry.path().filename().string();
			if (name.size() <= p.prefix.size() + p.suffix.size() ||
			    !name.starts_with(p.prefix) || !name.ends_with(p.suffix))
				continue;
			const std::string middle = name.substr(
			        p.prefix.size(), name.size() - p.prefix.size() - p.suffix.size());
			const std::size_t digits = middle.find_first_not_of(' ');
			long long n = 0;
			const char *end = middle.data() + middle.size();
			if (digits == std::string::npos)
				continue;
			if (const auto [ptr, err] = std::from_chars(middle.data() + digits, end, n);
			    err != std::errc() || ptr != end || n < 0 || p.name(n) != name)
				continue;
			lowest = lowest ? std::min(*lowest, n) : n;
		}
		if (!lowest)
			return makeError(ErrorCode::NotFound,
			                 "--stills '" + pattern + "': no file in " +
			                         folder.string() + " matches the pattern");
		start = *lowest;
	}
	std::vector<fs::path> images;
	for (long long n = start; fs::exists(p.path(n), ec); ++n)
		images.push_back(p.path(n));
	return images;
}

/// The take folder being written and where it goes once complete. Removes
/// the partial folder unless commit() succeeded.
class PartialTake
{
public:
	explicit PartialTake(fs::path final) : final_(std::move(final))
	{
		partial_ = final_;
		partial_ += ".partial-" + std::to_string(::getpid());
	}
	~PartialTake()
	{
		if (!committed_) {
			std::error_code ec;
			fs::remove_all(partial_, ec);
		}
	}
	PartialTake(const PartialTake &) = delete;
	PartialTake &operator=(const PartialTake &) = delete;

	const fs::path &dir() const { return partial_; }

	/// Renames the partial folder to the take's name; never replaces what
	/// is there (a folder that appeared meanwhile, even an empty one).
	Result<void> commit()
	{
		int moved = ::renameat2(AT_FDCWD, partial_.c_str(), AT_FDCWD, final_.c_str(),
		                        RENAME_NOREPLACE);
		if (moved != 0 && (errno == EINVAL || errno == ENOSYS)) {
			// A file system without RENAME_NOREPLACE: check, then rename
			// (which would replace an empty folder made in between).
			std::error_code ec;
			if (fs::exists(final_, ec))
				errno = EEXIST;
			else
				moved = ::rename(partial_.c_str(), final_.c_str());
		}
		if (moved != 0) {
			const int err = errno;
			return makeError(
			        ErrorCode::IoError,
			        final_.string() + ": cannot move the imported take there (" +
			                std::string(err == EEXIST ? "exists already; a take "
			                                            "is never overwritten"
			                                          : std::strerror(err)) +
			                ")");
		}
		committed_ = true;
		return {};
	}

private:
	fs::path final_, partial_;
	bool committed_ = false;
};

/// The take folder --out names, refused when it exists.
Result<fs::path> takeFolder(const std::string &out)
{
	fs::path dir(out);
	if (!dir.has_filename())
		dir = dir.parent_path();
	std::error_code ec;
	if (dir.empty())
		return makeError(ErrorCode::InvalidArgument, "--out: no take folder named");
	if (fs::exists(dir, ec) || fs::is_symlink(dir, ec))
		return makeError(ErrorCode::InvalidArgument,
		                 dir.string() + ": exists already; a take is never overwritten");
	return dir;
}

/// One camera of the generated rig snapshot.
struct RigEntry {
	std::string id, device;
	int width = 0, height = 0;
	double rate = 0;
	std::optional<double> position, angleDeg, latitudeDeg;
};

/// A small rig file describing the imported cameras (the take's rig snapshot).
std::string rigSnapshot(const std::string &name, const std::string &codec, std::string_view format,
                        const std::vector<RigEntry> &cameras, const std::string &what)
{
	std::string y = "# Generated by timeslice import from " + what +
	                ": the cameras of an imported take\n"
	                "# (backend import: files, not devices).\n"
	                "version: 1\n"
	                "name: " +
	                yamlQuoted(name) + "\nrecording: { codec: " + codec + " }\ncameras:\n";
	for (const auto &c : cameras) {
		y += "  - { id: " + yamlQuoted(c.id) +
		     ", backend: import, device: " + yamlQuoted(c.device) +
		     ", format: " + std::string(format) + ", size: [" + std::to_string(c.width) +
		     ", " + std::to_string(c.height) + "], rate: " + number(c.rate);
		if (c.angleDeg)
			y += ", angle_deg: " + number(*c.angleDeg);
		else if (c.position)
			y += ", position: " + number(*c.position);
		std::vector<std::string> options;
		if (c.latitudeDeg)
			options.push_back("latitude_deg: \"" + number(*c.latitudeDeg) + "\"");
		if (!options.empty())
			y += ", options: { " + join(options) + " }";
		y += " }\n";
	}
	return y;
}

core::TakeManifest baseManifest(const fs::path &take, const std::string &codec)
{
	core::TakeManifest m;
	m.name = take.filename().string();
	m.startTimeUtc = utcNow(); // when it was imported: the files' own time is unknown
	m.storage = codec;
	return m;
}

/// Where a camera goes: its index (nothing said), a position along the
/// rig, or an angle.
struct Placement {
	double position = 0;
	bool given = false; ///< Placed by the user, not only by its index.
	bool isAngle = false; ///< position is an angle in degrees (rig angle_deg).
	std::optional<double> latitudeDeg;
};

/// Appends camera \p id (backend "import", \p device the source as given)
/// to the manifest and the rig snapshot's entries.
void addCamera(core::TakeManifest &manifest, std::vector<RigEntry> &rig, const std::string &id,
               const std::string &device, core::PixelFormat format, cv::Size size, double rate,
               const Placement &place)
{
	core::TakeCamera c;
	c.id = id;
	c.backend = "import";
	c.device = device;
	c.format = format;
	c.width = size.width;
	c.height = size.height;
	c.rate = rate;
	c.position = place.position; // an angle as the rig's angle_deg is stored
	c.positionGiven = place.given;
	manifest.cameras.push_back(c);
	// A rig file camera without a position sits at its index.
	RigEntry entry { id, device, size.width, size.height, rate, {}, {}, {} };
	if (place.isAngle)
		entry.angleDeg = place.position;
	else if (place.given)
		entry.position = place.position;
	entry.latitudeDeg = place.latitudeDeg;
	rig.push_back(entry);
}

/// Statistics from the journals, the manifest marked complete, the partial
/// folder moved into place.
Result<void> finishTake(PartialTake &partial, core::TakeWriter &writer,
                        core::TakeManifest &manifest,
                        const std::vector<std::vector<core::JournalRecord>> &records)
{
	bool any = false;
	for (std::size_t i = 0; i < manifest.cameras.size(); ++i) {
		core::statsFromJournal(records[i], manifest.cameras[i]);
		// The take starts with its earliest frame, on the clock the frames carry.
		if (manifest.cameras[i].frames > 0) {
			manifest.startHostNs = any ? std::min(manifest.startHostNs,
			                                      manifest.cameras[i].firstHostNs)
			                           : manifest.cameras[i].firstHostNs;
			any = true;
		}
	}
	manifest.complete = true;
	manifest.stopReason = "imported";
	if (auto ok = writer.writeManifest(manifest); !ok)
		return ok;
	return partial.commit();
}

/// A frame of \p format from an 8-bit BGR image (packed rows).
cv::Mat toFormat(const cv::Mat &bgr, core::PixelFormat format)
{
	cv::Mat out;
	if (format == core::PixelFormat::Mono8)
		cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
	else
		out = bgr.isContinuous() ? bgr : bgr.clone();
	return out;
}

void printSummary(const core::TakeManifest &m, const fs::path &take,
                  const std::vector<std::string> &notes)
{
	const std::string format =
	        m.cameras.empty() ? "" : std::string(core::pixelFormatName(m.cameras[0].format));
	std::printf("take %s: %zu cameras imported (%s, %s)\n", take.c_str(), m.cameras.size(),
	            m.storage.c_str(), format.c_str());
	for (std::size_t i = 0; i < m.cameras.size(); ++i) {
		const auto &c = m.cameras[i];
		std::printf("  %-12s %6llu frames %s @ %g fps, position %g%s  from %s\n",
		            c.id.c_str(), static_cast<unsigned long long>(c.frames),
		            sizeText(c.width, c.height).c_str(), c.rate, c.position,
		            notes[i].c_str(), c.device.c_str());
	}
}

// ---------------------------------------------------------------- stills

/// A stills import, checked before anything is written.
struct StillsPlan {
	std::vector<fs::path> images;
	std::optional<std::map<std::string, ViewAngle>> angles;
	cv::Mat first; ///< The first image (it sets the size).
	core::TakeManifest manifest;
};

Result<StillsPlan> planStills(const ImportArgs &args, const fs::path &take,
                              core::PixelFormat format)
{
	StillsPlan plan;
	auto pattern = parsePattern(args.stills);
	if (!pattern)
		return std::unexpected(pattern.error());
	auto images = expandPattern(*pattern, args.stills, args.first);
	if (!images)
		return std::unexpected(images.error());
	plan.images = std::move(*images);
	if (!args.anglesFile.empty()) {
		auto angles = readViewAngles(args.anglesFile);
		if (!angles)
			return std::unexpected(angles.error());
		for (const auto &image : plan.images)
			if (!angles->contains(image.filename().string()))
				return makeError(ErrorCode::InvalidArgument,
				                 args.anglesFile + ": lists no angle for " +
				                         image.string());
		plan.angles = std::move(*angles);
	}
	if (!args.ids.empty() && args.ids.size() != plan.images.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "--ids names " + std::to_string(args.ids.size()) +
		                         " cameras, but " + args.stills + " matches " +
		                         std::to_string(plan.images.size()) + " images (" +
		                         plan.images.front().string() + " .. " +
		                         plan.images.back().string() + ")");
	auto first = core::readImage(plan.images.front());
	if (!first)
		return std::unexpected(first.error());
	plan.first = std::move(*first);

	plan.manifest = baseManifest(take, args.codec);
	std::vector<RigEntry> rig;
	std::set<std::string> used;
	for (std::size_t i = 0; i < plan.images.size(); ++i) {
		const fs::path &image = plan.images[i];
		Placement place { static_cast<double>(i), false, false, {} };
		if (plan.angles) {
			const ViewAngle &a = plan.angles->at(image.filename().string());
			place = { a.angleDeg, true, true, a.latitudeDeg };
		}
		addCamera(plan.manifest, rig,
		          args.ids.empty() ? plainUniqueId(image, i, used) : args.ids[i],
		          image.string(), format, plan.first.size(), 0 /* one instant */, place);
	}
	plan.manifest.rigSnapshot =
	        rigSnapshot(plan.manifest.name, args.codec, core::pixelFormatName(format), rig,
	                    "still images " + args.stills);
	return plan;
}

/// Writes one frame per view at timestamp 0; every view must have the
/// first one's size.
Result<std::vector<std::vector<core::JournalRecord>>>
writeStills(StillsPlan &plan, core::TakeWriter &writer, core::PixelFormat format, bool quiet)
{
	const bool tty = ::isatty(STDERR_FILENO) != 0;
	const std::size_t n = plan.images.size();
	std::vector<std::vector<core::JournalRecord>> records(n);
	for (std::size_t i = 0; i < n; ++i) {
		if (gInterrupted)
			return makeError(ErrorCode::Cancelled, "interrupted; nothing imported");
		Result<cv::Mat> image = i == 0 ? Result<cv::Mat>(std::move(plan.first))
		                               : core::readImage(plan.images[i]);
		if (!image)
			return std::unexpected(image.error());
		const cv::Size size(plan.manifest.cameras[i].width,
		                    plan.manifest.cameras[i].height);
		if (image->size() != size)
			return makeError(ErrorCode::InvalidArgument,
			                 plan.images[i].string() + " is " +
			                         sizeText(image->cols, image->rows) + ", but " +
			                         plan.images.front().string() + " is " +
			                         sizeText(size.width, size.height) +
			                         ": every view of a take has one size");
		const cv::Mat frame = toFormat(*image, format);
		auto written = writer.camera(i).writeFrame(0, 0, 0, frame.data,
		                                           frame.total() * frame.elemSize());
		if (!written)
			return std::unexpected(written.error());
		records[i].push_back(*written);
		if (!quiet && (tty || i + 1 == n))
			std::fprintf(stderr,
			             tty ? "\rimport: %zu/%zu views, 1 frame each\033[K"
			                 : "import: %zu/%zu views, 1 frame each\n",
			             i + 1, n);
	}
	if (!quiet && tty)
		std::fprintf(stderr, "\n");
	return records;
}

int runStills(const ImportArgs &args)
{
	auto format = core::parsePixelFormat(args.format);
	if (!format)
		return fail(format.error());
	auto take = takeFolder(args.out);
	if (!take)
		return fail(take.error());
	auto plan = planStills(args, *take, *format);
	if (!plan)
		return fail(plan.error());
	InterruptGuard interrupts;
	PartialTake partial(*take);
	auto writer = core::TakeWriter::create(partial.dir(), plan->manifest);
	if (!writer)
		return fail(writer.error());
	auto records = writeStills(*plan, **writer, *format, args.quiet);
	if (!records)
		return fail(records.error());
	if (auto ok = finishTake(partial, **writer, plan->manifest, *records); !ok)
		return fail(ok.error());
	std::vector<std::string> notes(plan->images.size());
	for (std::size_t i = 0; plan->angles && i < notes.size(); ++i)
		if (const auto &lat =
		            plan->angles->at(plan->images[i].filename().string()).latitudeDeg)
			notes[i] = " (latitude " + number(*lat) + ")";
	printSummary(plan->manifest, *take, notes);
	return 0;
}

// ---------------------------------------------------------------- video files

#ifdef TS_HAVE_FFMPEG

using core::internal::av::errorText;
using core::internal::av::InputPtr;

/// What the video stream of a file is, before any frame is decoded.
/// \todo The file backend opens the same stream (capture/backends/file);
/// a probe exported by capture would serve both.
struct VideoProbe {
	int width = 0, height = 0;
	double rate = 0; ///< Frames per second (FFmpeg's guess from the stream).
	AVRational timeBase { 1, 1 };
	std::int64_t startPts = 0; ///< The stream's start, in timeBase units.
	std::int64_t frames = 0; ///< As the container says; 0 when unknown.
	bool audio = false;
};

Result<VideoProbe> probeVideo(const std::string &path)
{
	std::error_code ec;
	if (!fs::exists(path, ec))
		return makeError(ErrorCode::NotFound, path + ": no such file");
	if (fs::is_directory(path, ec))
		return makeError(ErrorCode::InvalidArgument,
		                 path + ": is a folder, not a video file");
	// Failures come back as values with FFmpeg's message (as in the file
	// backend); its own log would only repeat them.
	av_log_set_level(AV_LOG_FATAL);
	AVFormatContext *raw = nullptr;
	if (const int e = avformat_open_input(&raw, path.c_str(), nullptr, nullptr); e < 0)
		return makeError(ErrorCode::InvalidData,
		                 path + ": cannot be read as a video file (" + errorText(e) + ")");
	InputPtr format(raw);
	if (const int e = avformat_find_stream_info(format.get(), nullptr); e < 0)
		return makeError(ErrorCode::InvalidData,
		                 path + ": cannot read its streams (" + errorText(e) + ")");
	VideoProbe p;
	for (unsigned i = 0; i < format->nb_streams; ++i)
		p.audio = p.audio || format->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_AUDIO;
	const int stream =
	        av_find_best_stream(format.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
	if (stream < 0)
		return makeError(ErrorCode::InvalidData,
		                 path + ": no video stream" + (p.audio ? " (sound only)" : ""));
	AVStream *st = format->streams[stream];
	p.width = st->codecpar->width;
	p.height = st->codecpar->height;
	if (p.width <= 0 || p.height <= 0)
		return makeError(ErrorCode::InvalidData,
		                 path + ": its video stream has no frame size");
	const AVRational rate = av_guess_frame_rate(format.get(), st, nullptr);
	p.rate = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0;
	p.timeBase = st->time_base;
	p.startPts = st->start_time == AV_NOPTS_VALUE ? 0 : st->start_time;
	p.frames = std::max<std::int64_t>(st->nb_frames, 0);
	return p;
}

/// The file source counts timestamps from the stream's start; the take
/// keeps the file's own clock. Back to pts (exact for time bases of a
/// nanosecond or coarser), then to nanoseconds from the file's zero.
std::int64_t fileClockNs(std::int64_t fromStartNs, const VideoProbe &p)
{
	constexpr AVRational kNs { 1, 1'000'000'000 };
	const std::int64_t pts = av_rescale_q(fromStartNs, kNs, p.timeBase);
	return av_rescale_q(pts + p.startPts, p.timeBase, kNs);
}

/// One video file being imported as one camera.
struct VideoCamera {
	std::string path; ///< As given.
	VideoProbe probe;
	std::unique_ptr<capture::Source> source;
	core::TakeCameraWriter *writer = nullptr;
	std::vector<core::JournalRecord> records; // the worker's until done
	std::optional<core::Error> error; // the worker's until done
	std::string warning; // the worker's until done
	bool audioKept = false; // the worker's until done
	std::int64_t audioStartNs = 0; // on the frames' clock, once kept
	std::atomic<std::uint64_t> frames { 0 };
	std::atomic<bool> done { false };
};

/// Decodes every frame of \p cam (up to \p maxFrames) into its writer,
/// then keeps its sound as audio.wav in \p cameraDir.
void importVideo(VideoCamera &cam, std::uint64_t maxFrames, const fs::path &cameraDir,
                 std::atomic<bool> &stop)
{
	auto failed = [&](const core::Error &e) {
		cam.error = e;
		stop.store(true);
	};
	if (auto ok = cam.source->start(); !ok) {
		failed(ok.error());
		cam.done.store(true);
		return;
	}
	std::int64_t lastNs = 0;
	while (!stop.load() && !gInterrupted && (maxFrames == 0 || cam.frames.load() < maxFrames)) {
		auto next = cam.source->next();
		if (!next) {
			failed(core::Error { next.error().code,
			                     cam.path + ": " + next.error().message });
			break;
		}
		if (!*next)
			break; // end of the file
		const capture::Frame &f = **next;
		const std::int64_t ns = fileClockNs(f.deviceNs, cam.probe);
		if (!cam.records.empty() && ns <= lastNs && cam.warning.empty())
			cam.warning = "timestamps do not increase at frame " +
			              std::to_string(f.sequence) + " (" + std::to_string(ns) +
			              " ns after " + std::to_string(lastNs) + " ns)";
		lastNs = ns;
		auto written =
		        cam.writer->writeFrame(f.sequence, ns, ns, f.data.data(), f.data.size());
		if (!written) {
			failed(written.error());
			break;
		}
		cam.records.push_back(*written);
		cam.frames.fetch_add(1);
	}
	cam.source->stop();
	if (!stop.load() && !gInterrupted && cam.probe.audio) {
		auto track = cam.source->audio();
		if (!track)
			cam.warning += (cam.warning.empty() ? "" : "; ") +
			               std::string("its sound was not kept: ") +
			               track.error().message;
		else if (track->channels > 0) {
			if (auto ok = capture::writeWav(cameraDir / "audio.wav", *track); !ok) {
				failed(ok.error());
			} else {
				cam.audioKept = true;
				// The track's start counts from the video stream's start.
				cam.audioStartNs = fileClockNs(0, cam.probe) + track->startNs;
			}
		}
	}
	cam.done.store(true);
}

std::string progressLine(const std::vector<std::unique_ptr<VideoCamera>> &cams,
                         const core::TakeManifest &m, std::uint64_t maxFrames)
{
	std::string line = "import:";
	for (std::size_t i = 0; i < cams.size(); ++i) {
		std::int64_t total = cams[i]->probe.frames;
		if (maxFrames > 0 && (total == 0 || static_cast<std::uint64_t>(total) > maxFrames))
			total = static_cast<std::int64_t>(maxFrames);
		line += (i ? " | " : " ") + m.cameras[i].id + " " +
		        std::to_string(cams[i]->frames.load()) +
		        (total > 0 ? "/" + std::to_string(total) : std::string()) + " frames" +
		        (cams[i]->done.load() ? " done" : "");
	}
	return line;
}

/// A video import, checked and opened before anything is written.
struct VideoPlan {
	std::vector<std::unique_ptr<VideoCamera>> cams;
	core::TakeManifest manifest;
};

Result<VideoPlan> planFiles(const ImportArgs &args, const fs::path &take, core::PixelFormat format)
{
	const std::size_t n = args.files.size();
	auto counts = [&](const std::vector<auto> &list, const char *option, const char *what) {
		return list.empty() || list.size() == n
		               ? Result<void> {}
		               : makeError(ErrorCode::InvalidArgument,
		                           std::string(option) + " names " +
		                                   std::to_string(list.size()) + " " + what +
		                                   " for " + std::to_string(n) + " files");
	};
	for (auto ok : { counts(args.ids, "--ids", "cameras"),
	                 counts(args.positions, "--positions", "positions"),
	                 counts(args.anglesDeg, "--angles-deg", "angles") })
		if (!ok)
			return std::unexpected(ok.error());
	VideoPlan plan;
	// Every file is probed before anything is written: a file that cannot
	// be read, or is of another size, leaves nothing behind.
	for (const auto &file : args.files) {
		auto probe = probeVideo(file);
		if (!probe)
			return std::unexpected(probe.error());
		if (const VideoCamera *first = plan.cams.empty() ? nullptr : plan.cams[0].get();
		    first &&
		    (probe->width != first->probe.width || probe->height != first->probe.height))
			return makeError(ErrorCode::InvalidArgument,
			                 file + " is " + sizeText(probe->width, probe->height) +
			                         ", but " + first->path + " is " +
			                         sizeText(first->probe.width, first->probe.height) +
			                         ": every camera of a take has one frame size "
			                         "(scale the files first, e.g. ffmpeg -vf "
			                         "scale=W:H)");
		auto cam = std::make_unique<VideoCamera>();
		cam->path = file;
		cam->probe = *probe;
		plan.cams.push_back(std::move(cam));
	}
	plan.manifest = baseManifest(take, args.codec);
	std::vector<RigEntry> rig;
	std::set<std::string> used;
	for (std::size_t i = 0; i < n; ++i) {
		VideoCamera &cam = *plan.cams[i];
		Placement place { static_cast<double>(i), false, false, {} };
		if (!args.anglesDeg.empty())
			place = { args.anglesDeg[i], true, true, {} };
		else if (!args.positions.empty())
			place = { args.positions[i], true, false, {} };
		const cv::Size size(cam.probe.width, cam.probe.height);
		addCamera(plan.manifest, rig,
		          args.ids.empty() ? plainUniqueId(cam.path, i, used) : args.ids[i],
		          cam.path, format, size, cam.probe.rate, place);
		// The file backend decodes; unpaced, it delivers as fast as it
		// decodes and waits for its reader.
		capture::CameraConfig config;
		config.id = plan.manifest.cameras[i].id;
		config.backend = "file";
		config.device = cam.path;
		config.format = format;
		config.width = size.width;
		config.height = size.height;
		config.rate = cam.probe.rate;
		config.options["paced"] = "false";
		auto source = capture::openSource(config);
		if (!source)
			return std::unexpected(source.error());
		cam.source = std::move(*source);
	}
	plan.manifest.rigSnapshot = rigSnapshot(plan.manifest.name, args.codec,
	                                        core::pixelFormatName(format), rig, "video files");
	return plan;
}

/// Decodes every file into its camera, side by side (one decoder thread
/// each, as many at once as there are cores; each camera's frames stay in
/// their order), with progress on stderr.
Result<void> decodeFiles(VideoPlan &plan, core::TakeWriter &writer, const fs::path &dir,
                         const ImportArgs &args)
{
	auto &cams = plan.cams;
	const std::size_t n = cams.size();
	for (std::size_t i = 0; i < n; ++i)
		cams[i]->writer = &writer.camera(i);
	std::atomic<bool> stop { false };
	std::atomic<std::size_t> nextCamera { 0 };
	const std::size_t workers =
	        std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, n);
	std::vector<std::jthread> threads;
	for (std::size_t w = 0; w < workers; ++w)
		threads.emplace_back([&] {
			for (std::size_t i; (i = nextCamera.fetch_add(1)) < n;)
				importVideo(*cams[i], args.maxFrames,
				            dir / plan.manifest.cameras[i].id, stop);
		});
	const bool tty = ::isatty(STDERR_FILENO) != 0;
	std::vector<bool> reported(n, false);
	auto lastLine = std::chrono::steady_clock::now();
	for (bool all = false; !all;) {
		std::this_thread::sleep_for(std::chrono::milliseconds(100));
		all = std::all_of(cams.begin(), cams.end(),
		                  [](const auto &c) { return c->done.load(); });
		if (args.quiet)
			continue;
		for (std::size_t i = 0; i < n; ++i) {
			if (!cams[i]->done.load() || reported[i])
				continue;
			reported[i] = true;
			if (!cams[i]->error && !stop.load() && !gInterrupted)
				std::fprintf(
				        stderr, "%simport: %s: %llu frames from %s%s\n",
				        tty ? "\r\033[K" : "", plan.manifest.cameras[i].id.c_str(),
				        static_cast<unsigned long long>(cams[i]->frames.load()),
				        cams[i]->path.c_str(),
				        cams[i]->audioKept ? ", sound kept" : "");
		}
		const auto now = std::chrono::steady_clock::now();
		const std::string line = progressLine(cams, plan.manifest, args.maxFrames);
		if (tty) {
			std::fprintf(stderr, all ? "\r\033[K" : "\r%s\033[K", line.c_str());
		} else if (now - lastLine >= std::chrono::seconds(2) && !all) {
			std::fprintf(stderr, "%s\n", line.c_str());
			lastLine = now;
		}
	}
	threads.clear(); // joins
	for (const auto &cam : cams)
		if (cam->error)
			return makeError(cam->error->code,
			                 cam->error->message + "; nothing imported");
	if (gInterrupted)
		return makeError(ErrorCode::Cancelled, "interrupted; nothing imported");
	for (std::size_t i = 0; i < n; ++i) {
		if (!cams[i]->warning.empty())
			std::fprintf(stderr, "timeslice: warning: %s: %s\n", cams[i]->path.c_str(),
			             cams[i]->warning.c_str());
		if (cams[i]->records.empty())
			return makeError(ErrorCode::InvalidData,
			                 cams[i]->path + ": no frame decoded; nothing imported");
		// Where time alignment finds it: on the frames' device clock.
		if (cams[i]->audioKept)
			plan.manifest.cameras[i].audioStartNs = cams[i]->audioStartNs;
	}
	return {};
}

int runFiles(const ImportArgs &args)
{
	auto format = core::parsePixelFormat(args.format);
	if (!format)
		return fail(format.error());
	auto take = takeFolder(args.out);
	if (!take)
		return fail(take.error());
	auto plan = planFiles(args, *take, *format);
	if (!plan)
		return fail(plan.error());
	InterruptGuard interrupts;
	PartialTake partial(*take);
	auto writer = core::TakeWriter::create(partial.dir(), plan->manifest);
	if (!writer)
		return fail(writer.error());
	if (auto ok = decodeFiles(*plan, **writer, partial.dir(), args); !ok)
		return fail(ok.error());
	std::vector<std::vector<core::JournalRecord>> records;
	std::vector<std::string> notes;
	for (auto &cam : plan->cams) {
		records.push_back(std::move(cam->records));
		notes.push_back(cam->audioKept ? ", sound kept" : "");
	}
	if (auto ok = finishTake(partial, **writer, plan->manifest, records); !ok)
		return fail(ok.error());
	printSummary(plan->manifest, *take, notes);
	return 0;
}

#else

int runFiles(const ImportArgs &)
{
	return fail("importing video files needs FFmpeg's libraries, which this build does not "
	            "have (--stills works without them)");
}

#endif

int runImport(const ImportArgs &args)
{
	if (args.stills.empty() && args.files.empty())
		return fail("nothing to import: name video files, or --stills PATTERN (see "
		            "timeslice import --help)");
	if (!args.stills.empty() && !args.files.empty())
		return fail("--stills imports numbered images; it takes no video files (" +
		            args.files.front() + ")");
	if (!args.stills.empty())
		return runStills(args);
	return runFiles(args);
}

} // namespace

Command addImportCommand(CLI::App &app)
{
	auto args = std::make_shared<ImportArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "import",
	        "Turn footage not recorded by timeslice record into a take.\n"
	        "\n"
	        "Video files, one camera each (any container FFmpeg reads):\n"
	        "  timeslice import left.mp4 centre.mov right.mkv --out takes/street\n"
	        "  timeslice import a.mp4 b.mp4 c.mp4 --out takes/arc --angles-deg=-20,0,20\n"
	        "  timeslice import a.mp4 b.mp4 --out takes/ab --ids left,right --codec ffv1\n"
	        "Every frame is kept (nothing is dropped). Device and host timestamps are both\n"
	        "the frame's presentation time on the file's own clock, in ns (the first one\n"
	        "may be non-zero); the rate is the stream's frame rate; a file's sound is kept\n"
	        "as <id>/audio.wav. All files must have one frame size.\n"
	        "\n"
	        "Still images of one instant, one camera each (a numbered printf pattern;\n"
	        "numbers from --first or the lowest that exists, up to the first gap):\n"
	        "  timeslice import --stills 'temple/templeR%04d.png' \\\n"
	        "      --angles temple/templeR_ang.txt --out takes/temple\n"
	        "  timeslice import --stills 'ring/view%02d.png' --first 1 --out takes/ring\n"
	        "One frame per camera at timestamp 0. The angles file holds Middlebury's\n"
	        "\"latitude longitude image\" lines (the position is the longitude; the\n"
	        "latitude goes into the rig snapshot) or \"image angle_deg\" lines.\n"
	        "\n"
	        "Camera ids are the file stems (made unique and folder-safe) unless --ids;\n"
	        "positions are the order given unless --positions, --angles-deg or --angles\n"
	        "(an angle in degrees is the position, as angle_deg in a rig file).\n"
	        "An existing take is never overwritten; on any error (or Ctrl-C) nothing is\n"
	        "left behind. Exit code 1 on error.");
	cmd->add_option("files", args->files, "Video files, one per camera, in rig order");
	auto *stills = cmd->add_option("--stills", args->stills,
	                               "Numbered still images, e.g. 'views/view%04d.png'");
	cmd->add_option("--out", args->out, "The new take folder (must not exist)")->required();
	cmd->add_option("--ids", args->ids, "Camera ids, comma-separated (default: file stems)")
	        ->delimiter(',');
	auto *positions =
	        cmd->add_option("--positions", args->positions,
	                        "Camera positions along the rig, comma-separated (default: "
	                        "0, 1, 2, ...)")
	                ->delimiter(',');
	auto *anglesDeg =
	        cmd->add_option("--angles-deg", args->anglesDeg,
	                        "Camera angles in degrees, comma-separated (e.g. -20,0,20)")
	                ->delimiter(',');
	auto *anglesFile = cmd->add_option("--angles", args->anglesFile,
	                                   "With --stills: angles file (Middlebury "
	                                   "\"lat lon image\" or \"image angle_deg\" lines)");
	auto firstValue = std::make_shared<long long>(0);
	auto *first = cmd->add_option("--first", *firstValue,
	                              "With --stills: the first number (default: the lowest "
	                              "existing)");
	cmd->add_option("--codec", args->codec, "Frame store")
	        ->check(CLI::IsMember({ "raw", "ffv1" }))
	        ->capture_default_str();
	cmd->add_option("--format", args->format, "Pixel format of the frames")
	        ->check(CLI::IsMember({ "bgr8", "mono8" }))
	        ->capture_default_str();
	auto *maxFrames = cmd->add_option("--max-frames", args->maxFrames,
	                                  "Import at most this many frames per file (0: all)");
	cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
	positions->excludes(anglesDeg);
	stills->excludes(positions)->excludes(anglesDeg)->excludes(maxFrames);
	anglesFile->needs(stills);
	first->needs(stills);
	return { cmd, [args, first, firstValue] {
		        if (first->count() > 0)
			        args->first = *firstValue;
		        return runImport(*args);
		} };
}

} // namespace timeslice::app
