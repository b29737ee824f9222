// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/image_io.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using timeslice::core::checkPair;
using timeslice::core::ErrorCode;
using timeslice::core::readImage;
using timeslice::core::writeImage;

namespace {

/// A fresh, empty folder per test, removed afterwards.
class ImageIoTest : public timeslice::test::ScratchDirTest
{
};

void writeBytes(const fs::path &path, const std::string &bytes)
{
	std::ofstream out(path, std::ios::binary);
	out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string readBytes(const fs::path &path)
{
	std::ifstream in(path, std::ios::binary);
	return std::string(std::istreambuf_iterator<char>(in), {});
}

bool identical(const cv::Mat &a, const cv::Mat &b)
{
	return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

} // namespace

TEST_F(ImageIoTest, PngRoundTripIsBitExact)
{
	const cv::Mat image = timeslice::test::texturedImage({ 97, 61 }, 7);
	const fs::path path = dir_ / "frame.png";
	ASSERT_TRUE(writeImage(path, image));
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(back->type(), CV_8UC3);
	EXPECT_TRUE(identical(*back, image));
	// Channel order on disk is RGB: an independent decoder agrees with us.
	EXPECT_TRUE(identical(cv::imread(path.string(), cv::IMREAD_COLOR), image));
}

TEST_F(ImageIoTest, ReadsImagesWrittenByOthersInBgrOrder)
{
	cv::Mat image(4, 5, CV_8UC3, cv::Scalar(10, 20, 230)); // BGR: red
	const fs::path path = dir_ / "red.png";
	ASSERT_TRUE(cv::imwrite(path.string(), image));
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(back->at<cv::Vec3b>(2, 3), cv::Vec3b(10, 20, 230));
}

TEST_F(ImageIoTest, GreyPngReadsAsThreeEqualChannels)
{
	cv::Mat grey(6, 9, CV_8UC1);
	for (int y = 0; y < grey.rows; ++y)
		for (int x = 0; x < grey.cols; ++x)
			grey.at<uchar>(y, x) = static_cast<uchar>(y * 40 + x * 3);
	const fs::path path = dir_ / "grey.png";
	ASSERT_TRUE(writeImage(path, grey));
	EXPECT_EQ(cv::imread(path.string(), cv::IMREAD_UNCHANGED).channels(), 1);
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	ASSERT_EQ(back->type(), CV_8UC3);
	std::vector<cv::Mat> planes;
	cv::split(*back, planes);
	for (const cv::Mat &plane : planes)
		EXPECT_TRUE(identical(plane, grey));
}

TEST_F(ImageIoTest, AlphaIsDropped)
{
	cv::Mat bgra(3, 3, CV_8UC4, cv::Scalar(1, 2, 3, 0));
	const fs::path path = dir_ / "alpha.png";
	ASSERT_TRUE(cv::imwrite(path.string(), bgra));
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	ASSERT_EQ(back->type(), CV_8UC3);
	EXPECT_EQ(back->at<cv::Vec3b>(1, 1), cv::Vec3b(1, 2, 3));
}

TEST_F(ImageIoTest, SixteenBitPngIsScaledToEightBits)
{
	cv::Mat wide(2, 3, CV_16UC3);
	wide.at<cv::Vec3w>(0, 0) = cv::Vec3w(0, 257 * 10, 65535);
	wide.at<cv::Vec3w>(0, 1) = cv::Vec3w(257 * 128, 257 * 200, 257 * 1);
	wide.at<cv::Vec3w>(0, 2) = cv::Vec3w(65535, 65535, 0);
	wide.row(1).setTo(cv::Scalar(257 * 77, 257 * 78, 257 * 79));
	const fs::path path = dir_ / "wide.png";
	ASSERT_TRUE(writeImage(path, wide));
	const cv::Mat onDisk = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
	ASSERT_EQ(onDisk.type(), CV_16UC3);
	EXPECT_TRUE(identical(onDisk, wide));
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	ASSERT_EQ(back->type(), CV_8UC3);
	EXPECT_EQ(back->at<cv::Vec3b>(0, 0), cv::Vec3b(0, 10, 255));
	EXPECT_EQ(back->at<cv::Vec3b>(0, 1), cv::Vec3b(128, 200, 1));
	EXPECT_EQ(back->at<cv::Vec3b>(0, 2), cv::Vec3b(255, 255, 0));
	EXPECT_EQ(back->at<cv::Vec3b>(1, 2), cv::Vec3b(77, 78, 79));
}

TEST_F(ImageIoTest, FloatTiffIsClampedAndScaled)
{
	cv::Mat hdr(2, 4, CV_32FC3);
	hdr.at<cv::Vec3f>(0, 0) = cv::Vec3f(-0.5f, 0.0f, 1.0f);
	hdr.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.6f, 2.0f, 0.2f);
	hdr.at<cv::Vec3f>(0, 2) = cv::Vec3f(0.25f, 0.75f, 10.0f);
	hdr.at<cv::Vec3f>(0, 3) = cv::Vec3f(1.0f, 1.0f, 1.0f);
	hdr.row(1).setTo(cv::Scalar(0.1, 0.2, 0.4));
	const fs::path path = dir_ / "float.tif";
	// Uncompressed: OpenCV's default for float TIFF is lossy SGI LogLuv.
	ASSERT_TRUE(cv::imwrite(path.string(), hdr, { cv::IMWRITE_TIFF_COMPRESSION, 1 }));
	ASSERT_EQ(cv::imread(path.string(), cv::IMREAD_UNCHANGED).depth(), CV_32F);
	auto back = readImage(path);
	ASSERT_TRUE(back) << back.error().message;
	EXPECT_EQ(back->at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
	EXPECT_EQ(back->at<cv::Vec3b>(0, 1), cv::Vec3b(153, 255, 51));
	EXPECT_EQ(back->at<cv::Vec3b>(0, 2), cv::Vec3b(64, 191, 255));
	EXPECT_EQ(back->at<cv::Vec3b>(1, 0), cv::Vec3b(26, 51, 102));
}

TEST_F(ImageIoTest, MissingFileIsNotFound)
{
	const fs::path path = dir_ / "nothing.png";
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::NotFound);
	EXPECT_EQ(result.error().message, path.string() + ": no such file");
}

TEST_F(ImageIoTest, DirectoryIsInvalidData)
{
	const fs::path path = dir_ / "folder.png";
	fs::create_directory(path);
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("directory"), std::string::npos);
}

TEST_F(ImageIoTest, EmptyFileIsInvalidData)
{
	const fs::path path = dir_ / "empty.png";
	writeBytes(path, "");
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("empty"), std::string::npos);
}

TEST_F(ImageIoTest, TextFileNamedPngIsInvalidData)
{
	const fs::path path = dir_ / "notes.png";
	writeBytes(path, "These are not pixels.\nJust some notes about the shoot.\n");
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("not a readable image"), std::string::npos);
}

TEST_F(ImageIoTest, TruncatedPngIsInvalidData)
{
	const fs::path path = dir_ / "cut.png";
	ASSERT_TRUE(writeImage(path, timeslice::test::texturedImage({ 128, 96 }, 3)));
	ASSERT_TRUE(readImage(path));
	const std::string bytes = readBytes(path);
	ASSERT_GT(bytes.size(), 1000u);
	writeBytes(path, bytes.substr(0, bytes.size() / 2));
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("truncated"), std::string::npos)
	        << result.error().message;
}

TEST_F(ImageIoTest, CorruptPngDataIsInvalidData)
{
	// The chunk structure is intact, so only the decoder can notice: the
	// compressed pixels in the first IDAT chunk are overwritten.
	const fs::path path = dir_ / "corrupt.png";
	ASSERT_TRUE(writeImage(path, timeslice::test::texturedImage({ 128, 96 }, 4)));
	std::string bytes = readBytes(path);
	const std::size_t idat = bytes.find("IDAT");
	ASSERT_NE(idat, std::string::npos);
	ASSERT_GT(bytes.size(), idat + 600);
	for (std::size_t i = idat + 100; i < idat + 600; ++i)
		bytes[i] = static_cast<char>(i * 37);
	writeBytes(path, bytes);
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("corrupt"), std::string::npos)
	        << result.error().message;
}

TEST_F(ImageIoTest, OnePixelImageIsRejected)
{
	const fs::path path = dir_ / "dot.png";
	ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(1, 1, CV_8UC3, cv::Scalar(1, 2, 3))));
	auto result = readImage(path);
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidData);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_NE(result.error().message.find("1x1"), std::string::npos);

	ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(1, 5, CV_8UC3, cv::Scalar(1, 2, 3))));
	EXPECT_FALSE(readImage(path));
	ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(2, 2, CV_8UC3, cv::Scalar(1, 2, 3))));
	EXPECT_TRUE(readImage(path));
}

TEST(CheckPair, AcceptsEqualSizes)
{
	const cv::Mat a(4, 6, CV_8UC3), b(4, 6, CV_8UC3);
	EXPECT_TRUE(checkPair(a, b, "left.png", "right.png"));
}

TEST(CheckPair, SizeMismatchNamesBothFilesAndSizes)
{
	const cv::Mat a(480, 640, CV_8UC3), b(540, 960, CV_8UC3);
	auto result = checkPair(a, b, "left.png", "right.png");
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidArgument);
	const std::string &m = result.error().message;
	EXPECT_NE(m.find("left.png is 640x480"), std::string::npos) << m;
	EXPECT_NE(m.find("right.png is 960x540"), std::string::npos) << m;
}

TEST(CheckPair, TooSmallIsRejected)
{
	const cv::Mat a(1, 1, CV_8UC3), b(1, 1, CV_8UC3);
	auto result = checkPair(a, b, "a.png", "b.png");
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(result.error().message.find("a.png"), std::string::npos);
	EXPECT_FALSE(checkPair(cv::Mat(), cv::Mat(), "a.png", "b.png"));
}

TEST_F(ImageIoTest, WriteToMissingFolderFailsAndLeavesNothing)
{
	const fs::path path = dir_ / "absent" / "frame.png";
	auto result = writeImage(path, cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(9)));
	ASSERT_FALSE(result);
	EXPECT_EQ(result.error().code, ErrorCode::IoError);
	EXPECT_NE(result.error().message.find(path.string()), std::string::npos);
	EXPECT_FALSE(fs::exists(dir_ / "absent"));
	EXPECT_TRUE(listing().empty());
}

TEST_F(ImageIoTest, WriteLeavesNoTemporaryFileBehind)
{
	const fs::path path = dir_ / "frame.png";
	ASSERT_TRUE(writeImage(path, timeslice::test::texturedImage({ 32, 24 }, 1)));
	// Overwriting an existing file goes through the same rename.
	ASSERT_TRUE(writeImage(path, timeslice::test::texturedImage({ 32, 24 }, 2)));
	EXPECT_EQ(listing(), std::vector<std::string> { "frame.png" });
	auto back = readImage(path);
	ASSERT_TRUE(back);
	EXPECT_TRUE(identical(*back, timeslice::test::texturedImage({ 32, 24 }, 2)));
}

TEST_F(ImageIoTest, WriteRejectsBadImagesAndFormats)
{
	auto empty = writeImage(dir_ / "a.png", cv::Mat());
	ASSERT_FALSE(empty);
	EXPECT_EQ(empty.error().code, ErrorCode::InvalidArgument);
	auto floats = writeImage(dir_ / "b.png", cv::Mat(4, 4, CV_32FC3));
	ASSERT_FALSE(floats);
	EXPECT_EQ(floats.error().code, ErrorCode::InvalidArgument);
	auto format = writeImage(dir_ / "c.notaformat", cv::Mat(4, 4, CV_8UC3));
	ASSERT_FALSE(format);
	EXPECT_EQ(format.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(format.error().message.find("c.notaformat"), std::string::npos);
	EXPECT_TRUE(listing().empty());
}

TEST_F(ImageIoTest, WritesOtherFormatsByExtension)
{
	const cv::Mat image = timeslice::test::texturedImage({ 40, 30 }, 5);
	for (const char *name : { "frame.tif", "frame.bmp" }) {
		ASSERT_TRUE(writeImage(dir_ / name, image)) << name;
		auto back = readImage(dir_ / name);
		ASSERT_TRUE(back) << name;
		EXPECT_TRUE(identical(*back, image)) << name;
	}
	ASSERT_TRUE(writeImage(dir_ / "frame.jpg", image));
	auto jpeg = readImage(dir_ / "frame.jpg");
	ASSERT_TRUE(jpeg);
	EXPECT_LT(cv::norm(*jpeg, image, cv::NORM_L1) / image.total() / 3, 12.0);
	// A non-contiguous view (a crop) is written as what it shows.
	const cv::Mat crop = image(cv::Rect(3, 4, 20, 10));
	ASSERT_TRUE(writeImage(dir_ / "crop.png", crop));
	auto back = readImage(dir_ / "crop.png");
	ASSERT_TRUE(back);
	EXPECT_TRUE(identical(*back, crop));
}

TEST_F(ImageIoTest, PrintsTimingAt960x540)
{
	const cv::Mat image = timeslice::test::texturedImage({ 960, 540 }, 11);
	const fs::path path = dir_ / "timing.png";
	const auto t0 = std::chrono::steady_clock::now();
	ASSERT_TRUE(writeImage(path, image));
	const auto t1 = std::chrono::steady_clock::now();
	ASSERT_TRUE(readImage(path));
	const auto t2 = std::chrono::steady_clock::now();
	std::printf("960x540 PNG: write %.1f ms, read %.1f ms\n",
	            std::chrono::duration<double, std::milli>(t1 - t0).count(),
	            std::chrono::duration<double, std::milli>(t2 - t1).count());
}
