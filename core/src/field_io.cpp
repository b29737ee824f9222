// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/field_io.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "io_internal.h"

namespace timeslice::core {

namespace fs = std::filesystem;

namespace {

// Middlebury .flo: "PIEH" (the float 202021.25), int32 width, int32 height,
// then height rows of width interleaved (u, v) float32, all little-endian.
constexpr float kFloMagic = 202021.25f;
constexpr int kFloMaxSide = 100000;
constexpr std::uintmax_t kFloHeaderBytes = 12;
// EXR fields: the sizes the rest of the project handles (see image_io.cpp).
constexpr int kExrMaxSide = 16384;
constexpr std::int64_t kExrMaxPixels = std::int64_t { 64 } << 20;
// Middlebury readers treat |value| > 1e9 as unknown; NaN is written as 1e10
// so such readers see "unknown", and values with |value| >= 1e9 read as NaN.
constexpr float kFloUnknownWritten = 1e10f;
constexpr float kFloUnknownThreshold = 1e9f;

enum class FieldFormat { Flo, Exr, Unknown };

FieldFormat formatOf(const fs::path &path)
{
	std::string ext = path.extension().string();
	std::transform(ext.begin(), ext.end(), ext.begin(),
	               [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
	if (ext == ".flo")
		return FieldFormat::Flo;
	if (ext == ".exr")
		return FieldFormat::Exr;
	return FieldFormat::Unknown;
}

Result<void> unknownExtension(const fs::path &path)
{
	return makeError(ErrorCode::InvalidArgument,
	                 path.string() + ": unknown field format (expected .flo or .exr)");
}

template <typename T> T toLittleEndian(T value)
{
	if constexpr (std::endian::native == std::endian::big) {
		auto bits = std::bit_cast<std::array<std::uint8_t, sizeof(T)>>(value);
		std::reverse(bits.begin(), bits.end());
		return std::bit_cast<T>(bits);
	}
	return value;
}

// The conversion is its own inverse.
template <typename T> T fromLittleEndian(T value)
{
	return toLittleEndian(value);
}

Result<void> writeFlo(const fs::path &path, const cv::Mat &field)
{
	if (auto ok = internal::checkOutputFolder(path); !ok)
		return ok;
	const int width = field.cols, height = field.rows;
	std::vector<float> samples(static_cast<std::size_t>(width) * height * 2);
	for (int y = 0; y < height; ++y) {
		const float *row = field.ptr<float>(y);
		float *dst = samples.data() + static_cast<std::size_t>(y) * width * 2;
		for (int i = 0; i < width * 2; ++i) {
			const float value = std::isnan(row[i]) ? kFloUnknownWritten : row[i];
			dst[i] = toLittleEndian(value);
		}
	}
	const std::array<std::uint32_t, 3> header = {
		toLittleEndian(std::bit_cast<std::uint32_t>(kFloMagic)),
		toLittleEndian(static_cast<std::uint32_t>(width)),
		toLittleEndian(static_cast<std::uint32_t>(height)),
	};

	const fs::path temporary = internal::temporarySibling(path);
	bool ok = false;
	{
		std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
		if (out) {
			out.write(reinterpret_cast<const char *>(header.data()), sizeof(header));
			out.write(reinterpret_cast<const char *>(samples.data()),
			          static_cast<std::streamsize>(samples.size() * sizeof(float)));
			out.close();
			ok = !out.fail();
		}
	}
	if (!ok) {
		std::error_code ignored;
		fs::remove(temporary, ignored);
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write the field file");
	}
	return internal::commitTemporary(temporary, path);
}

Result<void> writeExr(const fs::path &path, const cv::Mat &field)
{
	OIIO::ImageSpec spec(field.cols, field.rows, 2, OIIO::TypeDesc::FLOAT);
	spec.channelnames = { "u", "v" };
	spec.attribute("compression", "zip"); // lossless; keeps every float bit
	return internal::writeImageAtomic(path, spec, OIIO::TypeDesc::FLOAT, field.data,
	                                  static_cast<OIIO::stride_t>(field.step[0]));
}

Result<cv::Mat> readFlo(const fs::path &path)
{
	if (auto ok = internal::checkReadableFile(path); !ok)
		return std::unexpected(ok.error());
	std::error_code ec;
	const std::uintmax_t fileSize = fs::file_size(path, ec);
	if (ec)
		return makeError(ErrorCode::IoError, path.string() + ": " + ec.message());
	if (fileSize < kFloHeaderBytes)
		return makeError(ErrorCode::InvalidData, path.string() + ": truncated .flo file (" +
		                                                 std::to_string(fileSize) +
		                                                 " bytes, the header alone is 12)");
	std::ifstream in(path, std::ios::binary);
	std::array<std::uint32_t, 3> header {};
	if (!in.read(reinterpret_cast<char *>(header.data()), sizeof(header)))
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot read the .flo header");
	const float magic = std::bit_cast<float>(fromLittleEndian(header[0]));
	if (magic != kFloMagic)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": not a Middlebury .flo file (bad magic number)");
	const auto width = static_cast<std::int32_t>(fromLittleEndian(header[1]));
	const auto height = static_cast<std::int32_t>(fromLittleEndian(header[2]));
	if (width <= 0 || height <= 0 || width >= kFloMaxSide || height >= kFloMaxSide)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": bad size " + std::to_string(width) + "x" +
		                         std::to_string(height) + " in the .flo header");
	const std::uintmax_t expected =
	        kFloHeaderBytes + static_cast<std::uintmax_t>(width) * height * 2 * sizeof(float);
	if (fileSize != expected)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": " +
		                         (fileSize < expected ? "truncated" : "bad size") +
		                         " .flo file: header says " + std::to_string(width) + "x" +
		                         std::to_string(height) + ", which needs " +
		                         std::to_string(expected) + " bytes, the file has " +
		                         std::to_string(fileSize));

	cv::Mat field(height, width, CV_32FC2);
	if (!in.read(reinterpret_cast<char *>(field.data),
	             static_cast<std::streamsize>(expected - kFloHeaderBytes)))
		return makeError(ErrorCode::IoError, path.string() + ": cannot read the .flo data");
	const float nan = std::numeric_limits<float>::quiet_NaN();
	for (int y = 0; y < height; ++y) {
		auto *row = field.ptr<cv::Vec2f>(y);
		for (int x = 0; x < width; ++x) {
			cv::Vec2f &d = row[x];
			d[0] = fromLittleEndian(d[0]);
			d[1] = fromLittleEndian(d[1]);
			// Middlebury marks a whole pixel unknown if either component is.
			if (!(std::abs(d[0]) < kFloUnknownThreshold) ||
			    !(std::abs(d[1]) < kFloUnknownThreshold))
				d = cv::Vec2f(nan, nan);
		}
	}
	return field;
}

int findChannel(const OIIO::ImageSpec &spec, std::initializer_list<const char *> names)
{
	for (const char *name : names)
		for (int c = 0; c < spec.nchannels; ++c)
			if (spec.channel_name(c) == name)
				return c;
	return -1;
}

Result<cv::Mat> readExr(const fs::path &path)
{
	auto opened = internal::openImageInput(path);
	if (!opened)
		return std::unexpected(opened.error());
	OIIO::ImageInput &in = **opened;
	const OIIO::ImageSpec &spec = in.spec();
	if (spec.nchannels < 2)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": a field needs 2 channels, the file has " +
		                         std::to_string(spec.nchannels));
	if (spec.width < 1 || spec.height < 1)
		return makeError(ErrorCode::InvalidData, path.string() + ": image is empty");
	// Refused before any sample is allocated: a header can claim any size.
	if (spec.width > kExrMaxSide || spec.height > kExrMaxSide ||
	    std::int64_t(spec.width) * spec.height > kExrMaxPixels)
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": bad size " + std::to_string(spec.width) + "x" +
		                         std::to_string(spec.height) + " (at most " +
		                         std::to_string(kExrMaxSide) + " per side and " +
		                         std::to_string(kExrMaxPixels >> 20) + " Mi pixels)");
	// "u"/"v" as written by writeField(), else R/G motion vectors as other
	// tools write them, else simply the first two channels.
	int uChannel = findChannel(spec, { "u", "U" });
	int vChannel = findChannel(spec, { "v", "V" });
	if (uChannel < 0 || vChannel < 0) {
		uChannel = findChannel(spec, { "R", "r" });
		vChannel = findChannel(spec, { "G", "g" });
	}
	if (uChannel < 0 || vChannel < 0) {
		uChannel = 0;
		vChannel = 1;
	}
	// One read of the channels from u to v when they lie close together (the
	// usual case), else one read each: never more than 4 channels in memory.
	const int chBegin = std::min(uChannel, vChannel), chEnd = std::max(uChannel, vChannel) + 1;
	const int count = chEnd - chBegin;
	const bool together = count <= 4;
	cv::Mat all(spec.height, spec.width, CV_32FC(together ? count : 2));
	bool ok = true;
	if (together) {
		ok = in.read_image(0, 0, chBegin, chEnd, OIIO::TypeDesc::FLOAT, all.data);
	} else {
		const OIIO::stride_t pixelStride = 2 * sizeof(float);
		auto *base = reinterpret_cast<float *>(all.data);
		ok = in.read_image(0, 0, uChannel, uChannel + 1, OIIO::TypeDesc::FLOAT, base,
		                   pixelStride) &&
		     in.read_image(0, 0, vChannel, vChannel + 1, OIIO::TypeDesc::FLOAT, base + 1,
		                   pixelStride);
	}
	if (!ok || in.has_error()) {
		std::string detail = in.geterror();
		if (detail.empty())
			detail = OIIO::geterror();
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": truncated or corrupt field data" +
		                         (detail.empty() ? "" : " (" + detail + ")"));
	}
	in.close();
	in.geterror();
	if (!together)
		return all;
	cv::Mat field(spec.height, spec.width, CV_32FC2);
	const int fromTo[] = { uChannel - chBegin, 0, vChannel - chBegin, 1 };
	cv::mixChannels(&all, 1, &field, 1, fromTo, 2);
	return field;
}

// Baker et al., "A Database and Evaluation Methodology for Optical Flow"
// (IJCV 2011), colorcode.cpp: hue segments red-yellow, yellow-green,
// green-cyan, cyan-blue, blue-magenta, magenta-red, sized to perceptual
// differences. Entries are RGB.
constexpr int kRY = 15, kYG = 6, kGC = 4, kCB = 11, kBM = 13, kMR = 6;
constexpr int kWheelSize = kRY + kYG + kGC + kCB + kBM + kMR;

std::array<cv::Vec3f, kWheelSize> makeColourWheel()
{
	std::array<cv::Vec3f, kWheelSize> wheel {};
	int k = 0;
	// Integer division as in the reference code, so the colours match it.
	for (int i = 0; i < kRY; ++i)
		wheel[k++] = cv::Vec3f(255, 255 * i / kRY, 0);
	for (int i = 0; i < kYG; ++i)
		wheel[k++] = cv::Vec3f(255 - 255 * i / kYG, 255, 0);
	for (int i = 0; i < kGC; ++i)
		wheel[k++] = cv::Vec3f(0, 255, 255 * i / kGC);
	for (int i = 0; i < kCB; ++i)
		wheel[k++] = cv::Vec3f(0, 255 - 255 * i / kCB, 255);
	for (int i = 0; i < kBM; ++i)
		wheel[k++] = cv::Vec3f(255 * i / kBM, 0, 255);
	for (int i = 0; i < kMR; ++i)
		wheel[k++] = cv::Vec3f(255, 0, 255 - 255 * i / kMR);
	for (cv::Vec3f &c : wheel)
		c /= 255.0f;
	return wheel;
}

bool isKnown(const cv::Vec2f &d)
{
	return std::isfinite(d[0]) && std::isfinite(d[1]) &&
	       std::abs(d[0]) < kFloUnknownThreshold && std::abs(d[1]) < kFloUnknownThreshold;
}

// colorcode.cpp's computeColor(), returning BGR.
cv::Vec3b wheelColour(const std::array<cv::Vec3f, kWheelSize> &wheel, float fx, float fy)
{
	const float rad = std::sqrt(fx * fx + fy * fy);
	const float a = std::atan2(-fy, -fx) / static_cast<float>(CV_PI);
	const float fk = (a + 1.0f) / 2.0f * (kWheelSize - 1);
	const int k0 = std::clamp(static_cast<int>(fk), 0, kWheelSize - 1);
	const int k1 = (k0 + 1) % kWheelSize;
	const float f = fk - static_cast<float>(k0);
	cv::Vec3b bgr;
	for (int b = 0; b < 3; ++b) {
		float col = (1.0f - f) * wheel[k0][b] + f * wheel[k1][b];
		if (rad <= 1.0f)
			col = 1.0f - rad * (1.0f - col); // saturation grows with the magnitude
		else
			col *= 0.75f; // beyond the normalisation range: darker
		bgr[2 - b] = static_cast<std::uint8_t>(255.0f * col);
	}
	return bgr;
}

} // namespace

Result<void> writeField(const fs::path &path, const cv::Mat &flowRefToTgt)
{
	try {
		if (flowRefToTgt.empty() || flowRefToTgt.type() != CV_32FC2)
			return makeError(
			        ErrorCode::InvalidArgument,
			        path.string() +
			                ": a field must be a non-empty CV_32FC2 matrix, got " +
			                (flowRefToTgt.empty()
			                         ? std::string("an empty one")
			                         : cv::typeToString(flowRefToTgt.type())));
		switch (formatOf(path)) {
		case FieldFormat::Flo:
			if (flowRefToTgt.cols >= kFloMaxSide || flowRefToTgt.rows >= kFloMaxSide)
				return makeError(ErrorCode::InvalidArgument,
				                 path.string() + ": field too large for .flo");
			return writeFlo(path, flowRefToTgt);
		case FieldFormat::Exr:
			return writeExr(path, flowRefToTgt);
		case FieldFormat::Unknown:
			break;
		}
		return unknownExtension(path);
	} catch (const std::exception &e) {
		return makeError(ErrorCode::IoError,
		                 path.string() + ": cannot write (" + std::string(e.what()) + ")");
	}
}

Result<cv::Mat> readField(const fs::path &path)
{
	try {
		switch (formatOf(path)) {
		case FieldFormat::Flo:
			return readFlo(path);
		case FieldFormat::Exr:
			return readExr(path);
		case FieldFormat::Unknown:
			break;
		}
		return std::unexpected(unknownExtension(path).error());
	} catch (const std::exception &e) {
		return makeError(ErrorCode::InvalidData,
		                 path.string() + ": cannot read (" + std::string(e.what()) + ")");
	}
}

cv::Mat visualizeField(const cv::Mat &flowRefToTgt, float maxMagnitude)
{
	if (flowRefToTgt.empty() || flowRefToTgt.type() != CV_32FC2)
		return {};
	try {
		float scale = maxMagnitude;
		if (!(scale > 0.0f) || !std::isfinite(scale)) {
			scale = 0.0f;
			for (int y = 0; y < flowRefToTgt.rows; ++y) {
				const auto *row = flowRefToTgt.ptr<cv::Vec2f>(y);
				for (int x = 0; x < flowRefToTgt.cols; ++x)
					if (isKnown(row[x]))
						scale = std::max(scale,
						                 std::hypot(row[x][0], row[x][1]));
			}
			if (scale <= 0.0f)
				scale = 1.0f; // an all-zero field: everything white
		}
		static const std::array<cv::Vec3f, kWheelSize> wheel = makeColourWheel();
		cv::Mat out(flowRefToTgt.size(), CV_8UC3);
		// Each pixel depends on its own flow only, so the row split cannot
		// change the result.
		cv::parallel_for_(cv::Range(0, flowRefToTgt.rows), [&](const cv::Range &rows) {
			for (int y = rows.start; y < rows.end; ++y) {
				const auto *src = flowRefToTgt.ptr<cv::Vec2f>(y);
				auto *dst = out.ptr<cv::Vec3b>(y);
				for (int x = 0; x < flowRefToTgt.cols; ++x)
					dst[x] = isKnown(src[x])
					                 ? wheelColour(wheel, src[x][0] / scale,
					                               src[x][1] / scale)
					                 : cv::Vec3b(0, 0, 0);
			}
		});
		return out;
	} catch (const std::exception &) {
		return {};
	}
}

} // namespace timeslice::core
