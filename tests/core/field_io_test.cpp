// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/field_io.h"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using timeslice::core::ErrorCode;
using timeslice::core::readField;
using timeslice::core::visualizeField;
using timeslice::core::writeField;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

class FieldIoTest : public timeslice::test::ScratchDirTest
{
};

/// A field with varied values, -0.0, large finite values and NaN pixels.
cv::Mat randomField(cv::Size size, unsigned seed)
{
	cv::RNG rng(seed);
	cv::Mat field(size, CV_32FC2);
	rng.fill(field, cv::RNG::UNIFORM, cv::Scalar::all(-40), cv::Scalar::all(40));
	field.at<cv::Vec2f>(0, 0) = cv::Vec2f(-0.0f, 1e-30f);
	field.at<cv::Vec2f>(0, 1) = cv::Vec2f(3.0e8f, -9.9e8f);
	for (int i = 0; i < size.area() / 10; ++i)
		field.at<cv::Vec2f>(rng.uniform(1, size.height), rng.uniform(0, size.width)) =
		        cv::Vec2f(kNaN, kNaN);
	return field;
}

/// Same size and type; finite samples identical bit for bit, NaN where the
/// other is NaN.
::testing::AssertionResult sameBits(const cv::Mat &a, const cv::Mat &b)
{
	if (a.size() != b.size() || a.type() != b.type())
		return ::testing::AssertionFailure() << "size or type differs";
	for (int y = 0; y < a.rows; ++y)
		for (int x = 0; x < a.cols * 2; ++x) {
			const float p = a.ptr<float>(y)[x], q = b.ptr<float>(y)[x];
			if (std::isnan(p) != std::isnan(q) ||
			    (!std::isnan(p) && std::memcmp(&p, &q, sizeof(float)) != 0))
				return ::testing::AssertionFailure()
				       << "sample " << x << " of row " << y << ": " << p << " vs "
				       << q;
		}
	return ::testing::AssertionSuccess();
}

std::string readBytes(const fs::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::string(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const fs::path &path, const std::string &bytes)
{
	std::ofstream out(path, std::ios::binary);
	out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <typename T> void append(std::string &bytes, T value)
{
	char raw[sizeof(T)];
	std::memcpy(raw, &value, sizeof(T));
	bytes.append(raw, sizeof(T));
}

/// A hand-made .flo (little-endian host assumed, as on every CI machine).
std::string floBytes(float magic, std::int32_t width, std::int32_t height,
                     const std::vector<float> &samples)
{
	std::string bytes;
	append(bytes, magic);
	append(bytes, width);
	append(bytes, height);
	for (float s : samples)
		append(bytes, s);
	return bytes;
}

void expectFailure(const timeslice::core::Result<cv::Mat> &result, ErrorCode code,
                   const fs::path &path, const std::string &words)
{
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, code);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos)
	        << result.error().message;
	EXPECT_NE(result.error().message.find(words), std::string::npos) << result.error().message;
}

} // namespace

TEST_F(FieldIoTest, FloRoundTripIsBitExactIncludingNaN)
{
	const cv::Mat field = randomField({ 37, 23 }, 5);
	const fs::path path = dir_ / "field.flo";
	ASSERT_TRUE(writeField(path, field));
	auto back = readField(path);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_TRUE(sameBits(*back, field));
	EXPECT_EQ(listing(), std::vector<std::string> { "field.flo" });
}

TEST_F(FieldIoTest, FloLayoutIsMiddlebury)
{
	cv::Mat field(2, 3, CV_32FC2);
	for (int i = 0; i < 6; ++i)
		field.at<cv::Vec2f>(i / 3, i % 3) = cv::Vec2f(i + 0.5f, -i - 0.25f);
	field.at<cv::Vec2f>(1, 2) = cv::Vec2f(kNaN, kNaN);
	const fs::path path = dir_ / "layout.flo";
	ASSERT_TRUE(writeField(path, field));
	std::vector<float> samples;
	for (int i = 0; i < 5; ++i) {
		samples.push_back(i + 0.5f);
		samples.push_back(-i - 0.25f);
	}
	samples.push_back(1e10f); // NaN is written as a value Middlebury readers call unknown
	samples.push_back(1e10f);
	const std::string expected = floBytes(202021.25f, 3, 2, samples);
	EXPECT_EQ(expected.substr(0, 4), "PIEH");
	EXPECT_EQ(readBytes(path), expected);
}

TEST_F(FieldIoTest, FloUnknownValuesReadAsNaN)
{
	const fs::path path = dir_ / "unknown.flo";
	// Pixel 0 known; pixel 1 has Middlebury's 1e9 in u; pixel 2 a huge v;
	// pixel 3 an infinity. Unknown in one component makes the pixel unknown.
	writeBytes(path, floBytes(202021.25f, 2, 2,
	                          { 1.5f, -2.0f, 1e9f, 3.0f, 0.0f, -2e9f, 4.0f,
	                            std::numeric_limits<float>::infinity() }));
	auto field = readField(path);
	ASSERT_TRUE(field) << field.error().message;
	ASSERT_EQ(field->size(), cv::Size(2, 2));
	ASSERT_EQ(field->type(), CV_32FC2);
	EXPECT_EQ(field->at<cv::Vec2f>(0, 0), cv::Vec2f(1.5f, -2.0f));
	for (int i = 1; i < 4; ++i) {
		const cv::Vec2f d = field->at<cv::Vec2f>(i / 2, i % 2);
		EXPECT_TRUE(std::isnan(d[0]) && std::isnan(d[1])) << "pixel " << i;
	}
}

TEST_F(FieldIoTest, FloWithWrongMagicFails)
{
	const fs::path path = dir_ / "magic.flo";
	writeBytes(path, floBytes(202021.0f, 1, 1, { 0.0f, 0.0f }));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "magic");
}

TEST_F(FieldIoTest, TruncatedFloFails)
{
	const fs::path path = dir_ / "cut.flo";
	ASSERT_TRUE(writeField(path, randomField({ 8, 6 }, 1)));
	const std::string bytes = readBytes(path);
	writeBytes(path, bytes.substr(0, bytes.size() - 5));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "truncated");
	writeBytes(path, bytes.substr(0, 7));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "truncated");
	writeBytes(path, bytes + "extra");
	expectFailure(readField(path), ErrorCode::InvalidData, path, "bad size");
}

TEST_F(FieldIoTest, FloWithAbsurdSizeFails)
{
	const fs::path path = dir_ / "huge.flo";
	writeBytes(path, floBytes(202021.25f, 1 << 30, 1 << 30, { 0.0f, 0.0f }));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "bad size");
	writeBytes(path, floBytes(202021.25f, -3, 2, { 0.0f, 0.0f }));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "bad size");
	writeBytes(path, floBytes(202021.25f, 0, 5, {}));
	expectFailure(readField(path), ErrorCode::InvalidData, path, "bad size");
}

TEST_F(FieldIoTest, MissingFileIsNotFound)
{
	const fs::path path = dir_ / "none.flo";
	expectFailure(readField(path), ErrorCode::NotFound, path, "no such file");
	expectFailure(readField(dir_ / "none.exr"), ErrorCode::NotFound, dir_ / "none.exr",
	              "no such file");
}

TEST_F(FieldIoTest, ExrRoundTripIsBitExactIncludingNaN)
{
	const cv::Mat field = randomField({ 41, 29 }, 9);
	const fs::path path = dir_ / "field.exr";
	ASSERT_TRUE(writeField(path, field));
	auto back = readField(path);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_TRUE(sameBits(*back, field));
	EXPECT_EQ(listing(), std::vector<std::string> { "field.exr" });
}

TEST_F(FieldIoTest, ExrHasFloatChannelsNamedUV)
{
	const fs::path path = dir_ / "named.exr";
	ASSERT_TRUE(writeField(path, timeslice::test::constantField({ 5, 4 }, 1.25f, -3.5f)));
	auto in = OIIO::ImageInput::open(path.string());
	ASSERT_TRUE(in) << OIIO::geterror();
	const OIIO::ImageSpec &spec = in->spec();
	EXPECT_EQ(spec.width, 5);
	EXPECT_EQ(spec.height, 4);
	ASSERT_EQ(spec.nchannels, 2);
	EXPECT_EQ(spec.channel_name(0), "u");
	EXPECT_EQ(spec.channel_name(1), "v");
	EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
	std::vector<float> pixels(5 * 4 * 2, 0.0f);
	ASSERT_TRUE(in->read_image(0, 0, 0, 2, OIIO::TypeDesc::FLOAT, pixels.data()));
	for (std::size_t i = 0; i < pixels.size(); i += 2) {
		EXPECT_EQ(pixels[i], 1.25f);
		EXPECT_EQ(pixels[i + 1], -3.5f);
	}
}

TEST_F(FieldIoTest, ExrMotionVectorsInRedGreenAreRead)
{
	const fs::path path = dir_ / "rgb.exr";
	{
		auto out = OIIO::ImageOutput::create(path.string());
		ASSERT_TRUE(out);
		OIIO::ImageSpec spec(3, 2, 3, OIIO::TypeDesc::FLOAT);
		spec.channelnames = { "B", "R", "G" };
		ASSERT_TRUE(out->open(path.string(), spec));
		std::vector<float> pixels;
		for (int i = 0; i < 6; ++i)
			pixels.insert(pixels.end(), { 100.0f + i, 1.0f + i, -2.0f - i });
		ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()));
		ASSERT_TRUE(out->close());
	}
	auto field = readField(path);
	ASSERT_TRUE(field) << field.error().message;
	ASSERT_EQ(field->size(), cv::Size(3, 2));
	for (int i = 0; i < 6; ++i)
		EXPECT_EQ(field->at<cv::Vec2f>(i / 3, i % 3), cv::Vec2f(1.0f + i, -2.0f - i));
}

TEST_F(FieldIoTest, ExrWithOneChannelOrNotExrFails)
{
	const fs::path path = dir_ / "mono.exr";
	{
		auto out = OIIO::ImageOutput::create(path.string());
		ASSERT_TRUE(out);
		OIIO::ImageSpec spec(2, 2, 1, OIIO::TypeDesc::FLOAT);
		ASSERT_TRUE(out->open(path.string(), spec));
		const float pixels[4] = { 1, 2, 3, 4 };
		ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels));
		ASSERT_TRUE(out->close());
	}
	expectFailure(readField(path), ErrorCode::InvalidData, path, "2 channels");
	const fs::path text = dir_ / "text.exr";
	writeBytes(text, "not an EXR file at all");
	expectFailure(readField(text), ErrorCode::InvalidData, text, "not a readable image");
}

TEST_F(FieldIoTest, UnknownExtensionIsInvalidArgument)
{
	const cv::Mat field = timeslice::test::constantField({ 4, 4 }, 1, 2);
	auto written = writeField(dir_ / "field.png", field);
	ASSERT_FALSE(written);
	EXPECT_EQ(written.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(written.error().message.find("field.png"), std::string::npos);
	writeBytes(dir_ / "field.txt", "1 2 3");
	expectFailure(readField(dir_ / "field.txt"), ErrorCode::InvalidArgument, dir_ / "field.txt",
	              "unknown field format");
	EXPECT_EQ(listing(), std::vector<std::string> { "field.txt" });
	// Case does not matter.
	EXPECT_TRUE(writeField(dir_ / "upper.FLO", field));
	EXPECT_TRUE(readField(dir_ / "upper.FLO"));
}

TEST_F(FieldIoTest, WrongTypeIsInvalidArgument)
{
	for (const cv::Mat &bad : { cv::Mat(), cv::Mat(3, 3, CV_32FC3), cv::Mat(3, 3, CV_64FC2) }) {
		auto result = writeField(dir_ / "bad.flo", bad);
		ASSERT_FALSE(result);
		EXPECT_EQ(result.error().code, ErrorCode::InvalidArgument);
	}
	EXPECT_TRUE(listing().empty());
}

TEST_F(FieldIoTest, WriteToMissingFolderFailsAndLeavesNothing)
{
	const cv::Mat field = timeslice::test::constantField({ 4, 4 }, 1, 2);
	for (const char *name : { "f.flo", "f.exr" }) {
		const fs::path path = dir_ / "absent" / name;
		auto result = writeField(path, field);
		ASSERT_FALSE(result) << name;
		EXPECT_EQ(result.error().code, ErrorCode::IoError);
		EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	}
	EXPECT_TRUE(listing().empty());
}

TEST_F(FieldIoTest, NonContiguousFieldIsWrittenAsShown)
{
	const cv::Mat field = randomField({ 30, 20 }, 3);
	const cv::Mat crop = field(cv::Rect(4, 2, 11, 7));
	for (const char *name : { "crop.flo", "crop.exr" }) {
		ASSERT_TRUE(writeField(dir_ / name, crop)) << name;
		auto back = readField(dir_ / name);
		ASSERT_TRUE(back) << name;
		EXPECT_TRUE(sameBits(*back, crop.clone())) << name;
	}
}

namespace {

cv::Vec3b colourOf(float u, float v, float maxMagnitude)
{
	const cv::Mat out =
	        visualizeField(timeslice::test::constantField({ 2, 2 }, u, v), maxMagnitude);
	EXPECT_EQ(out.type(), CV_8UC3);
	return out.at<cv::Vec3b>(1, 1);
}

void expectNear(cv::Vec3b actual, cv::Vec3b expected, int tolerance)
{
	for (int c = 0; c < 3; ++c)
		EXPECT_LE(std::abs(actual[c] - expected[c]), tolerance)
		        << "channel " << c << ": " << actual << " vs " << expected;
}

} // namespace

TEST(VisualizeField, KnownColoursOfTheMiddleburyWheel)
{
	// Zero motion is white, whatever the normalisation.
	EXPECT_EQ(colourOf(0, 0, 5), cv::Vec3b(255, 255, 255));
	EXPECT_EQ(colourOf(0, 0, 0), cv::Vec3b(255, 255, 255));
	// +x at full magnitude is the wheel's first entry, pure red (BGR).
	EXPECT_EQ(colourOf(5, 0, 5), cv::Vec3b(0, 0, 255));
	// -x is half way round: colorwheel[27] = RGB(0, 255 - 255*2/11, 255).
	expectNear(colourOf(-5, 0, 5), cv::Vec3b(255, 209, 0), 1);
	// +y (downwards) lies between entries 13 and 14: orange-yellow.
	expectNear(colourOf(0, 5, 5), cv::Vec3b(0, 229, 255), 1);
	// -y lies between entries 40 and 41: violet.
	expectNear(colourOf(0, -5, 5), cv::Vec3b(255, 0, 88), 1);
	// Half the magnitude is half the saturation; beyond it, darker.
	expectNear(colourOf(2.5f, 0, 5), cv::Vec3b(127, 127, 255), 1);
	expectNear(colourOf(10, 0, 5), cv::Vec3b(0, 0, 191), 1);
	// NaN is black.
	EXPECT_EQ(colourOf(kNaN, kNaN, 5), cv::Vec3b(0, 0, 0));
	EXPECT_EQ(colourOf(kNaN, 1, 5), cv::Vec3b(0, 0, 0));
}

TEST(VisualizeField, NormalisesByTheLargestFiniteMagnitude)
{
	cv::Mat field(1, 4, CV_32FC2);
	field.at<cv::Vec2f>(0, 0) = cv::Vec2f(4, 0);
	field.at<cv::Vec2f>(0, 1) = cv::Vec2f(-2, 0);
	field.at<cv::Vec2f>(0, 2) = cv::Vec2f(kNaN, kNaN);
	field.at<cv::Vec2f>(0, 3) = cv::Vec2f(0, 0);
	const cv::Mat out = visualizeField(field);
	ASSERT_EQ(out.size(), field.size());
	EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
	expectNear(out.at<cv::Vec3b>(0, 1), cv::Vec3b(255, 232, 127), 1);
	EXPECT_EQ(out.at<cv::Vec3b>(0, 2), cv::Vec3b(0, 0, 0));
	EXPECT_EQ(out.at<cv::Vec3b>(0, 3), cv::Vec3b(255, 255, 255));
}

TEST(VisualizeField, WrongInputGivesEmptyImage)
{
	EXPECT_TRUE(visualizeField(cv::Mat()).empty());
	EXPECT_TRUE(visualizeField(cv::Mat(3, 3, CV_32FC3)).empty());
}

TEST(VisualizeField, IndependentOfThreadCount)
{
	const cv::Mat field = randomField({ 320, 240 }, 21);
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	const cv::Mat one = visualizeField(field);
	cv::setNumThreads(2);
	const cv::Mat two = visualizeField(field);
	cv::setNumThreads(threads);
	ASSERT_FALSE(one.empty());
	EXPECT_EQ(cv::norm(one, two, cv::NORM_INF), 0);
}

TEST_F(FieldIoTest, PrintsTimingAt960x540)
{
	const cv::Mat field = randomField({ 960, 540 }, 2);
	using Clock = std::chrono::steady_clock;
	auto ms = [](Clock::time_point a, Clock::time_point b) {
		return std::chrono::duration<double, std::milli>(b - a).count();
	};
	const auto t0 = Clock::now();
	ASSERT_TRUE(writeField(dir_ / "t.flo", field));
	const auto t1 = Clock::now();
	ASSERT_TRUE(readField(dir_ / "t.flo"));
	const auto t2 = Clock::now();
	ASSERT_TRUE(writeField(dir_ / "t.exr", field));
	const auto t3 = Clock::now();
	ASSERT_TRUE(readField(dir_ / "t.exr"));
	const auto t4 = Clock::now();
	ASSERT_FALSE(visualizeField(field).empty());
	const auto t5 = Clock::now();
	std::printf("960x540 field: .flo write %.1f ms, read %.1f ms; .exr write %.1f ms, read "
	            "%.1f ms; visualize %.1f ms\n",
	            ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t3, t4), ms(t4, t5));
}
