// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The clip writers' front: output names and formats, the spec's checks, the
// file handling that keeps half-written files out of sight, the sidecar.
#include "timeslice/effects/clip_writer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "clip_writer_internal.h"
#include "timeslice/core/internal/file_io.h"

namespace timeslice::effects {

namespace fs = std::filesystem;
using core::ErrorCode;
using core::makeError;

namespace {

constexpr double kMaxFps = 1000.0;
constexpr int kMaxSide = 32768;

constexpr std::array<std::string_view, 10> kX264Presets = {
	"ultrafast", "superfast", "veryfast", "faster",   "fast",
	"medium",    "slow",      "slower",   "veryslow", "placebo",
};

std::string lowercase(std::string text)
{
	std::transform(text.begin(), text.end(), text.begin(),
	               [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
	return text;
}

/// The nearest fraction to \p value with a denominator of at most
/// \p maxDen (continued fractions, then the best semiconvergent).
FrameRate nearestFraction(double value, long maxDen)
{
	long p0 = 0, q0 = 1, p1 = 1, q1 = 0;
	double x = value;
	for (int i = 0; i < 64; ++i) {
		const double a = std::floor(x);
		const long ai = static_cast<long>(a);
		if (q0 + ai * q1 > maxDen) {
			// The largest semiconvergent that fits, if it beats the convergent.
			const long k = (maxDen - q0) / q1;
			const long ps = p0 + k * p1, qs = q0 + k * q1;
			if (std::abs(static_cast<double>(ps) / static_cast<double>(qs) - value) <
			    std::abs(static_cast<double>(p1) / static_cast<double>(q1) - value)) {
				p1 = ps;
				q1 = qs;
			}
			break;
		}
		const long p2 = p0 + ai * p1, q2 = q0 + ai * q1;
		p0 = p1;
		q0 = q1;
		p1 = p2;
		q1 = q2;
		const double rest = x - a;
		if (rest < 1e-12)
			break;
		x = 1.0 / rest;
	}
	return FrameRate(static_cast<int>(p1), static_cast<int>(q1));
}

} // namespace

FrameRate::FrameRate(double fps)
{
	if (!std::isfinite(fps) || fps <= 0.0 || fps > 1e6)
		return;
	const double whole = std::round(fps);
	if (std::abs(fps - whole) <= 1e-9 * fps) {
		num = static_cast<int>(whole);
		return;
	}
	// NTSC-family rates are written rounded (23.976, 23.98, 29.97, 59.94):
	// within 0.02% of N / 1.001 they mean N * 1000 / 1001 exactly. Integers
	// below 500 are 0.1% away, so none is taken for one.
	const double ntsc = std::round(fps * 1.001);
	if (std::abs(fps * 1.001 - ntsc) <= 2e-4 * fps) {
		num = static_cast<int>(ntsc) * 1000;
		den = 1001;
		return;
	}
	*this = nearestFraction(fps, 1001);
}

std::string_view clipFormatName(ClipFormat format)
{
	switch (format) {
	case ClipFormat::Mp4H264:
		return "mp4 (H.264)";
	case ClipFormat::MovProRes:
		return "mov (ProRes 422 HQ)";
	case ClipFormat::MkvFfv1:
		return "mkv (FFV1)";
	case ClipFormat::ExrSequence:
		return "exr sequence";
	case ClipFormat::DpxSequence:
		return "dpx sequence";
	case ClipFormat::TiffSequence:
		return "tiff sequence";
	case ClipFormat::PngSequence:
		return "png sequence";
	}
	return "unknown";
}

namespace internal {

fs::path SequencePattern::frame(int number) const
{
	std::string digits = std::to_string(number);
	if (static_cast<int>(digits.size()) < width)
		digits.insert(0, static_cast<std::size_t>(width) - digits.size(), '0');
	return folder / (prefix + digits + suffix);
}

core::Result<SequencePattern> parseSequencePattern(const fs::path &output)
{
	const std::string name = output.filename().string();
	auto bad = [&](const std::string &why) -> core::Result<SequencePattern> {
		return makeError(ErrorCode::InvalidArgument,
		                 output.string() + ": " + why +
		                         " (an image sequence names its frames with one "
		                         "%d or %0Nd field, e.g. shot_%04d.exr)");
	};
	if (output.parent_path().string().find('%') != std::string::npos)
		return bad("a '%' in the folder's name");
	const std::size_t at = name.find('%');
	if (at == std::string::npos)
		return bad("no frame-number field");
	if (name.find('%', at + 1) != std::string::npos)
		return bad("more than one '%'");
	SequencePattern pattern;
	pattern.folder = output.parent_path();
	pattern.prefix = name.substr(0, at);
	std::size_t i = at + 1;
	if (i < name.size() && name[i] == '0') {
		++i;
		if (i >= name.size() || name[i] < '1' || name[i] > '9')
			return bad("the field's width must be 1 to 9");
		pattern.width = name[i] - '0';
		++i;
	}
	if (i >= name.size() || name[i] != 'd')
		return bad("the field is not %d or %0Nd");
	pattern.suffix = name.substr(i + 1);
	return pattern;
}

fs::path temporaryFor(const fs::path &path)
{
	static std::atomic<unsigned> counter { 0 };
	const unsigned n = counter.fetch_add(1, std::memory_order_relaxed);
	std::string name(1, '.');
	name += path.stem().string();
	name += ".tmp-";
	name += std::to_string(::getpid());
	name += '-';
	name += std::to_string(n);
	name += path.extension().string();
	return path.parent_path() / name;
}

core::Result<void> checkDestination(const fs::path &path, bool overwrite)
{
	const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
	std::error_code ec;
	if (!fs::is_directory(folder, ec))
		return makeError(ErrorCode::IoError, path.string() + ": cannot write, folder " +
		                                             folder.string() + " does not exist");
	const fs::file_status status = fs::symlink_status(path, ec);
	if (status.type() == fs::file_type::directory)
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": is a folder, not a file name");
	if (status.type() != fs::file_type::not_found && status.type() != fs::file_type::none &&
	    !overwrite)
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": exists already; clips never overwrite unless "
		                                 "told to (ClipSpec::overwrite)");
	return {};
}

core::Result<void> probeFolder(const fs::path &path)
{
	const fs::path probe = temporaryFor(path);
	const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write in folder " +
		                         (path.parent_path().empty()
		                                  ? std::string(".")
		                                  : path.parent_path().string()) +
		                         " (" + std::strerror(errno) + ")");
	::close(fd);
	removeQuietly(probe);
	return {};
}

core::Result<void> syncFile(const fs::path &temporary, const fs::path &path)
{
	const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
	if (fd < 0)
		return makeError(ErrorCode::IoError, path.string() +
		                                             ": cannot reopen the written file (" +
		                                             std::strerror(errno) + ")");
	const int err = ::fsync(fd) != 0 ? errno : 0;
	::close(fd);
	if (err != 0)
		return makeError(ErrorCode::IoError, path.string() +
		                                             ": cannot sync the written file (" +
		                                             std::strerror(err) + ")");
	return {};
}

core::Result<void> moveIntoPlace(const fs::path &temporary, const fs::path &path, bool overwrite)
{
	auto failed = [&](int err) -> core::Result<void> {
		if (err == EEXIST)
			return makeError(ErrorCode::InvalidArgument,
			                 path.string() + ": appeared while the clip was written; "
			                                 "not overwritten");
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot move the written file into place (" +
		                         std::strerror(err) + ")");
	};
	if (overwrite)
		return ::rename(temporary.c_str(), path.c_str()) == 0 ? core::Result<void> {}
		                                                      : failed(errno);
	if (::renameat2(AT_FDCWD, temporary.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0)
		return {};
	if (errno != EINVAL && errno != ENOSYS)
		return failed(errno);
	// A file system without RENAME_NOREPLACE: link() refuses an existing
	// name just as atomically.
	if (::link(temporary.c_str(), path.c_str()) != 0)
		return failed(errno);
	removeQuietly(temporary);
	return {};
}

core::Result<fs::path> stageText(const fs::path &path, const std::string &text)
{
	const fs::path temporary = temporaryFor(path);
	const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0)
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::strerror(errno) + ")");
	int err = core::internal::writeAllAndSync(
	        fd, reinterpret_cast<const std::uint8_t *>(text.data()), text.size());
	if (::close(fd) != 0 && err == 0)
		err = errno;
	if (err != 0) {
		removeQuietly(temporary);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::strerror(err) + ")");
	}
	return temporary;
}

core::Result<void> placeWithSidecar(const fs::path &output, const ClipSpec &spec,
                                    const std::function<core::Result<void>()> &place)
{
	if (spec.sidecar.empty())
		return place();
	const fs::path path = sidecarPath(output);
	auto staged = stageText(path, spec.sidecar);
	if (!staged)
		return std::unexpected(staged.error());
	if (auto ok = moveIntoPlace(*staged, path, spec.overwrite); !ok) {
		removeQuietly(*staged);
		return ok;
	}
	// The sidecar goes first: whoever sees the clip sees its sidecar.
	if (auto ok = place(); !ok) {
		removeQuietly(path);
		return ok;
	}
	return {};
}

void removeQuietly(const fs::path &path)
{
	std::error_code ignored;
	fs::remove(path, ignored);
}

core::Result<void> checkFrame(const fs::path &output, const ClipSpec &spec, const cv::Mat &frame,
                              int type, int index)
{
	auto describe = [](cv::Size s) {
		return std::to_string(s.width) + "x" + std::to_string(s.height);
	};
	if (frame.empty() || frame.dims != 2)
		return makeError(ErrorCode::InvalidArgument,
		                 output.string() + ": frame " + std::to_string(index) +
		                         " is empty or not a 2-D image");
	if (frame.size() != spec.size)
		return makeError(ErrorCode::InvalidArgument,
		                 output.string() + ": frame " + std::to_string(index) + " is " +
		                         describe(frame.size()) + ", the clip is " +
		                         describe(spec.size));
	if (frame.type() != CV_8UC3 && frame.type() != CV_32FC3)
		return makeError(ErrorCode::InvalidArgument,
		                 output.string() + ": frame " + std::to_string(index) +
		                         " is not CV_8UC3 or CV_32FC3 BGR");
	if (type != -1 && frame.type() != type)
		return makeError(ErrorCode::InvalidArgument,
		                 output.string() + ": frame " + std::to_string(index) + " is " +
		                         (frame.type() == CV_8UC3 ? "8-bit" : "float") +
		                         ", the clip's first frame was " +
		                         (type == CV_8UC3 ? "8-bit" : "float"));
	return {};
}

} // namespace internal

core::Result<ClipFormat> clipFormatOf(const fs::path &output)
{
	const std::string ext = lowercase(output.extension().string());
	const bool hasField = output.filename().string().find('%') != std::string::npos;
	auto video = [&](ClipFormat format) -> core::Result<ClipFormat> {
		if (hasField)
			return makeError(ErrorCode::InvalidArgument,
			                 output.string() +
			                         ": a video file has no frame-number field");
		return format;
	};
	auto sequence = [&](ClipFormat format) -> core::Result<ClipFormat> {
		if (auto pattern = internal::parseSequencePattern(output); !pattern)
			return std::unexpected(pattern.error());
		return format;
	};
	if (ext == ".mp4")
		return video(ClipFormat::Mp4H264);
	if (ext == ".mov")
		return video(ClipFormat::MovProRes);
	if (ext == ".mkv")
		return video(ClipFormat::MkvFfv1);
	if (ext == ".exr")
		return sequence(ClipFormat::ExrSequence);
	if (ext == ".dpx")
		return sequence(ClipFormat::DpxSequence);
	if (ext == ".tif" || ext == ".tiff")
		return sequence(ClipFormat::TiffSequence);
	if (ext == ".png")
		return sequence(ClipFormat::PngSequence);
	return makeError(ErrorCode::InvalidArgument,
	                 output.string() + ": unknown clip format '" + ext +
	                         "' (mp4, mov, mkv, or an exr, dpx, tif/tiff or png sequence)");
}

bool clipFormatAvailable(ClipFormat format)
{
	switch (format) {
	case ClipFormat::Mp4H264:
	case ClipFormat::MovProRes:
	case ClipFormat::MkvFfv1:
		return internal::videoFormatAvailable(format);
	default:
		return internal::sequenceFormatAvailable(format);
	}
}

core::Result<fs::path> sequenceFramePath(const fs::path &pattern, int number)
{
	auto format = clipFormatOf(pattern);
	if (!format)
		return std::unexpected(format.error());
	if (*format == ClipFormat::Mp4H264 || *format == ClipFormat::MovProRes ||
	    *format == ClipFormat::MkvFfv1)
		return makeError(ErrorCode::InvalidArgument,
		                 pattern.string() + ": a video file, not an image sequence");
	if (number < 0)
		return makeError(ErrorCode::InvalidArgument, pattern.string() + ": frame number " +
		                                                     std::to_string(number) +
		                                                     " is negative");
	auto parsed = internal::parseSequencePattern(pattern);
	if (!parsed)
		return std::unexpected(parsed.error());
	return parsed->frame(number);
}

fs::path sidecarPath(const fs::path &output)
{
	auto pattern = internal::parseSequencePattern(output);
	if (!pattern) {
		fs::path sidecar = output;
		sidecar += ".json";
		return sidecar;
	}
	auto isSeparator = [](char c) { return c == '_' || c == '.' || c == '-' || c == ' '; };
	std::string before = pattern->prefix;
	while (!before.empty() && isSeparator(before.back()))
		before.pop_back();
	// The suffix may be the extension alone (".exr"), which std::filesystem
	// would take for a hidden file's name.
	const std::size_t dot = pattern->suffix.rfind('.');
	const std::string ext = dot == std::string::npos ? "" : pattern->suffix.substr(dot);
	std::string after = pattern->suffix.substr(0, pattern->suffix.size() - ext.size());
	while (!after.empty() && isSeparator(after.front()))
		after.erase(after.begin());
	std::string stem = before;
	if (!before.empty() && !after.empty())
		stem += '_';
	stem += after;
	if (stem.empty())
		stem = "frames";
	return pattern->folder / (stem + ext + ".json");
}

core::Validation ClipSpec::validate() const
{
	std::string problems;
	auto problem = [&](const std::string &text) {
		if (!problems.empty())
			problems += "; ";
		problems += text;
	};
	if (size.width < 1 || size.height < 1 || size.width > kMaxSide || size.height > kMaxSide)
		problem("size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
		        " is outside 1..32768 per side");
	if (fps.num <= 0 || fps.den <= 0 || fps.value() > kMaxFps)
		problem("fps " + std::to_string(fps.num) + "/" + std::to_string(fps.den) +
		        " is not a rate above 0 and at most 1000");
	if (frames < 0)
		problem("frames " + std::to_string(frames) + " is negative");
	if (firstFrame < 0)
		problem("firstFrame " + std::to_string(firstFrame) + " is negative");
	if (crf < 0 || crf > 51)
		problem("crf " + std::to_string(crf) + " is outside 0..51");
	if (std::find(kX264Presets.begin(), kX264Presets.end(), preset) == kX264Presets.end())
		problem("preset '" + preset +
		        "' is not an x264 preset (ultrafast ... medium ... placebo)");
	if (threads < 1 || threads > 64)
		problem("threads " + std::to_string(threads) + " is outside 1..64");
	for (const auto &[key, value] : metadata)
		if (key.empty() || key.find('\0') != std::string::npos ||
		    value.find('\0') != std::string::npos)
			problem("metadata key '" + key + "' is empty or holds a NUL character");
	if (problems.empty())
		return {};
	return { core::Validity::Invalid, problems };
}

ClipWriter::~ClipWriter() = default;

core::Result<std::unique_ptr<ClipWriter>>
openClipWriter(const fs::path &output, const ClipSpec &spec, const AudioClip *audio)
{
	auto format = clipFormatOf(output);
	if (!format)
		return std::unexpected(format.error());
	if (const core::Validation v = spec.validate(); !v.ok())
		return makeError(ErrorCode::InvalidArgument, output.string() + ": " + v.message);
	if (!clipFormatAvailable(*format))
		return makeError(ErrorCode::Unsupported,
		                 output.string() + ": this build cannot write " +
		                         std::string(clipFormatName(*format)) +
		                         " (FFmpeg or one of its encoders is missing)");
	// The clip's own names first, so that a missing folder is reported
	// against the clip, then the sidecar's.
	auto sidecarFree = [&]() -> core::Result<void> {
		if (spec.sidecar.empty())
			return {};
		return internal::checkDestination(sidecarPath(output), spec.overwrite);
	};
	switch (*format) {
	case ClipFormat::Mp4H264:
	case ClipFormat::MovProRes:
	case ClipFormat::MkvFfv1:
		if (auto ok = internal::checkDestination(output, spec.overwrite); !ok)
			return std::unexpected(ok.error());
		if (auto ok = sidecarFree(); !ok)
			return std::unexpected(ok.error());
		return internal::openVideoWriter(output, *format, spec, audio);
	default: {
		if (audio)
			return makeError(ErrorCode::Unsupported,
			                 output.string() + ": an image sequence carries no sound; "
			                                   "write the audio to a file of its own");
		auto writer = internal::openSequenceWriter(output, *format, spec);
		if (writer)
			if (auto ok = sidecarFree(); !ok)
				return std::unexpected(ok.error());
		return writer;
	}
	}
}

core::Result<void> writeSidecar(const fs::path &output, const std::string &json, bool overwrite)
{
	if (auto format = clipFormatOf(output); !format)
		return std::unexpected(format.error());
	const fs::path path = sidecarPath(output);
	if (auto ok = internal::checkDestination(path, overwrite); !ok)
		return ok;
	auto temporary = internal::stageText(path, json);
	if (!temporary)
		return std::unexpected(temporary.error());
	if (auto ok = internal::moveIntoPlace(*temporary, path, overwrite); !ok) {
		internal::removeQuietly(*temporary);
		return ok;
	}
	return {};
}

} // namespace timeslice::effects
