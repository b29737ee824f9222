// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/image_io.h"

#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <string>

#include <opencv2/imgproc.hpp>

#include "io_internal.h"

namespace timeslice::core {

namespace {

// The largest image read: every side of a rig's cameras (16384) and at most
// 64 Mi pixels (an 8K frame is 33 Mi), so that its float copy stays near 1 GB.
constexpr int kMaxImageSide = 16384;
constexpr std::int64_t kMaxImagePixels = std::int64_t { 64 } << 20;

std::string sizeText(const cv::Mat &m)
{
	return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

bool isFloat(OIIO::TypeDesc t)
{
	return t.basetype == OIIO::TypeDesc::FLOAT || t.basetype == OIIO::TypeDesc::HALF ||
	       t.basetype == OIIO::TypeDesc::DOUBLE;
}

std::uint32_t bigEndian32(const unsigned char *bytes)
{
	return (std::uint32_t(bytes[0]) << 24) | (std::uint32_t(bytes[1]) << 16) |
	       (std::uint32_t(bytes[2]) << 8) | std::uint32_t(bytes[3]);
}

/// Walks the chunk headers of a PNG file (no decoding, no CRC check) and
/// reports a file that ends before its IEND chunk. The decoder would notice
/// too, but OpenImageIO 2.4's PNG reader leaks its error string when libpng
/// longjmps out of a short read (fixed upstream in OIIO PR #5289), and this
/// check names the missing part more clearly. Files that are not PNG pass.
Result<void> checkPngStructure(const std::filesystem::path &path)
{
	static constexpr unsigned char kSignature[8] = {
		0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'
	};
	std::ifstream in(path, std::ios::binary);
	unsigned char signature[8] = {};
	if (!in.read(reinterpret_cast<char *>(signature), sizeof(signature)) ||
	    std::memcmp(signature, kSignature, sizeof(kSignature)) != 0)
		return {};
	std::error_code ec;
	const std::uintmax_t fileSize = std::filesystem::file_size(path, ec);
	if (ec)
		return {};
	std::uintmax_t offset = sizeof(kSignature);
	for (;;) {
		unsigned char header[8];
		if (offset + sizeof(header) > fileSize ||
		    !in.read(reinterpret_cast<char *>(header), 8))
			return makeError(ErrorCode::InvalidData,
			                 path.string() + ": truncated PNG file (ends after " +
			                         std::to_string(fileSize) +
			                         " bytes, before its IEND chunk)");
		const std::uintmax_t length = bigEndian32(header);
		const std::string type(reinterpret_cast<const char *>(header + 4), 4);
		const std::uintmax_t end = offset + 8 + length + 4; // header, data, CRC
		if (end > fileSize)
			return makeError(ErrorCode::InvalidData,
			                 path.string() + ": truncated PNG file (chunk " + type +
			                         " needs " + std::to_string(end) +
			                         " bytes, the file has " +
			                         std::to_string(fileSize) + ")");
		if (type == "IEND")
			return {};
		offset = end;
		in.seekg(static_cast<std::streamoff>(offset));
	}
}

Result<cv::Mat> readImageImpl(const std::filesystem::path &path)
{
	if (auto ok = internal::checkReadableFile(path); !ok)
		return std::unexpected(ok.error());
	if (auto ok = checkPngStructure(path); !ok)
		return std::unexpected(ok.error());
	auto opened = internal::openImageInput(path);
	if (!opened)
		return std::unexpected(opened.error());
	OIIO::ImageInput &in = **opened;
	const OIIO::ImageSpec &spec = in.spec();
	if (spec.width < 2 || spec.height < 2)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": image is " + std::to_string(spec.width) + "x" +
		                         std::to_string(spec.height) +
		                         " pixels, at least 2x2 are needed");
	// Refused before any pixel is allocated: a header can claim any size.
	if (spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
	    std::int64_t(spec.width) * spec.height > kMaxImagePixels)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": image is " + std::to_string(spec.width) + "x" +
		                         std::to_string(spec.height) + " pixels, more than " +
		                         std::to_string(kMaxImageSide) + " per side or " +
		                         std::to_string(kMaxImagePixels / (1 << 20)) +
		                         " Mi pixels in all");

	// Colour is the first three channels (alpha and extra channels are not
	// read); anything with fewer than three channels is grey in channel 0.
	const int channels = spec.nchannels >= 3 ? 3 : 1;
	// Integer files are converted to 8 bits by OpenImageIO (16-bit v maps to
	// round(v / 257)); float files are read as float and clamped to [0,1] here.
	const bool floatFile = isFloat(spec.format);
	const int depth = floatFile ? CV_32F : CV_8U;
	cv::Mat pixels(spec.height, spec.width, CV_MAKETYPE(depth, channels));
	const OIIO::TypeDesc want = floatFile ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8;
	const bool ok = in.read_image(0, 0, 0, channels, want, pixels.data);
	// A truncated file can still report success from some plugins while
	// recording an error, so check both.
	if (!ok || in.has_error()) {
		std::string detail = in.geterror();
		if (detail.empty())
			detail = OIIO::geterror();
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": truncated or corrupt image data" +
		                         (detail.empty() ? "" : " (" + detail + ")"));
	}
	in.close();
	in.geterror(); // a close error after a complete read does not spoil the pixels

	if (floatFile) {
		cv::patchNaNs(pixels, 0.0);
		pixels.convertTo(pixels, CV_8U, 255.0); // saturate_cast clamps to [0,255]
	}
	cv::Mat bgr;
	if (channels == 3)
		cv::cvtColor(pixels, bgr, cv::COLOR_RGB2BGR);
	else
		cv::cvtColor(pixels, bgr, cv::COLOR_GRAY2BGR);
	return bgr;
}

Result<void> writeImageImpl(const std::filesystem::path &path, const cv::Mat &image)
{
	const int type = image.type();
	if (image.empty())
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": image to write is empty");
	if (type != CV_8UC3 && type != CV_8UC1 && type != CV_16UC3 && type != CV_16UC1)
		return makeError(ErrorCode::InvalidArgument,
		                 path.string() + ": cannot write image of type " +
		                         cv::typeToString(type) +
		                         " (8-bit or 16-bit, BGR or grey expected)");
	// A fresh buffer for RGB: converting into a header of \p image would
	// overwrite the caller's pixels.
	cv::Mat pixels;
	if (image.channels() == 3)
		cv::cvtColor(image, pixels, cv::COLOR_BGR2RGB);
	else
		pixels = image;
	const bool wide = image.depth() == CV_16U;
	const OIIO::TypeDesc format = wide ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
	OIIO::ImageSpec spec(pixels.cols, pixels.rows, pixels.channels(), format);
	return internal::writeImageAtomic(path, spec, format, pixels.data,
	                                  static_cast<OIIO::stride_t>(pixels.step[0]));
}

} // namespace

Result<cv::Mat> readImage(const std::filesystem::path &path)
{
	try {
		return readImageImpl(path);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": cannot read (" + std::string(e.what()) + ")");
	}
}

Result<void> writeImage(const std::filesystem::path &path, const cv::Mat &image)
{
	try {
		return writeImageImpl(path, image);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::string(e.what()) + ")");
	}
}

Result<void> checkPair(const cv::Mat &a, const cv::Mat &b, const std::string &nameA,
                       const std::string &nameB)
{
	const std::string sizes =
	        nameA + " is " + sizeText(a) + ", " + nameB + " is " + sizeText(b);
	if (a.cols < 2 || a.rows < 2 || b.cols < 2 || b.rows < 2)
		return makeError(ErrorCode::InvalidArgument,
		                 "images too small to pair (" + sizes + "; at least 2x2 needed)");
	if (a.size() != b.size())
		return makeError(ErrorCode::InvalidArgument,
		                 "images differ in size (" + sizes + ")");
	return {};
}

} // namespace timeslice::core
