// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The v4l2 backend behind its device interface, with a fake device: YUYV
// and MJPEG decoded, buffer timestamps and sequence numbers used (and
// extended across the 32-bit wrap), corrupt buffers and a device that goes
// quiet reported; and a clean error for a missing device node.
#include <deque>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "test_support.h"
#include "timeslice/capture/source.h"

#if TS_CAPTURE_HAVE_V4L2
#include "timeslice/capture/v4l2_device.h"

using namespace timeslice::capture;
using timeslice::core::ErrorCode;

namespace {

/// What the fake delivers per buffer.
struct FakeFrame {
	std::uint32_t sequence;
	std::int64_t timestampNs;
	unsigned seed; ///< texturedImage(size, seed) is the picture.
	bool error = false;
};

cv::Mat picture(unsigned seed)
{
	return timeslice::test::texturedImage(cv::Size(64, 48), seed);
}

/// Packs \p bgr as YUYV the way cameras send it: BT.601, video range.
std::vector<std::uint8_t> toYuyv(const cv::Mat &bgr)
{
	auto yuv = [](const cv::Vec3b &p) {
		const double b = p[0], g = p[1], r = p[2];
		return cv::Vec3d(16 + 0.257 * r + 0.504 * g + 0.098 * b,
		                 128 - 0.148 * r - 0.291 * g + 0.439 * b,
		                 128 + 0.439 * r - 0.368 * g - 0.071 * b);
	};
	std::vector<std::uint8_t> out(static_cast<std::size_t>(bgr.cols * bgr.rows * 2));
	for (int y = 0; y < bgr.rows; ++y)
		for (int x = 0; x < bgr.cols; x += 2) {
			const cv::Vec3d a = yuv(bgr.at<cv::Vec3b>(y, x)),
			                b = yuv(bgr.at<cv::Vec3b>(y, x + 1));
			std::uint8_t *p = &out[static_cast<std::size_t>((y * bgr.cols + x) * 2)];
			p[0] = cv::saturate_cast<std::uint8_t>(a[0]);
			p[1] = cv::saturate_cast<std::uint8_t>((a[1] + b[1]) / 2);
			p[2] = cv::saturate_cast<std::uint8_t>(b[0]);
			p[3] = cv::saturate_cast<std::uint8_t>((a[2] + b[2]) / 2);
		}
	return out;
}

class FakeV4l2 final : public V4l2Device
{
public:
	FakeV4l2(std::vector<std::uint32_t> formats, std::deque<FakeFrame> frames)
	    : formats_(std::move(formats)), frames_(std::move(frames))
	{}
	std::string describe() const override { return "/dev/fake0 (fake)"; }
	Result<std::vector<std::uint32_t>> formats() override { return formats_; }
	Result<V4l2Format> setFormat(std::uint32_t f, int w, int h) override
	{
		format_ = f;
		return V4l2Format { f, w + widthSkew, h, 0 };
	}
	Result<double> setFrameRate(double rate) override { return rate; }
	Result<void> allocateBuffers(int count) override
	{
		allocated = count;
		return {};
	}
	Result<void> streamOn() override
	{
		streaming = true;
		return {};
	}
	Result<void> streamOff() override
	{
		streaming = false;
		return {};
	}
	Result<std::optional<V4l2Buffer>> dequeue(int) override
	{
		if (!streaming || frames_.empty())
			return std::optional<V4l2Buffer> {}; // a quiet device: a timeout
		const FakeFrame f = frames_.front();
		frames_.pop_front();
		if (format_ == kFourccYuyv) {
			data_ = toYuyv(picture(f.seed));
		} else {
			cv::imencode(".jpg", picture(f.seed), data_,
			             { cv::IMWRITE_JPEG_QUALITY, 95 });
		}
		++outstanding;
		return std::optional<V4l2Buffer>(V4l2Buffer { 0, data_.data(), data_.size(),
		                                              f.sequence, f.timestampNs, f.error });
	}
	Result<void> requeue(int) override
	{
		--outstanding;
		return {};
	}

	int widthSkew = 0;
	int allocated = 0;
	int outstanding = 0;
	bool streaming = false;

private:
	std::vector<std::uint32_t> formats_;
	std::deque<FakeFrame> frames_;
	std::uint32_t format_ = 0;
	std::vector<std::uint8_t> data_;
};

CameraConfig config(PixelFormat format = PixelFormat::Bgr8)
{
	CameraConfig c;
	c.id = "usb";
	c.backend = "v4l2";
	c.device = "/dev/fake0";
	c.format = format;
	c.width = 64;
	c.height = 48;
	c.rate = 30;
	c.options["timeout_ms"] = "200";
	return c;
}

double meanDifference(const cv::Mat &a, const cv::Mat &b)
{
	return cv::norm(a, b, cv::NORM_L1) / static_cast<double>(a.total() * a.channels());
}

} // namespace

TEST(V4l2, DecodesYuyvWithBufferTimestampsAndSequences)
{
	// The driver's 32-bit counter wraps between the second and third frame.
	std::deque<FakeFrame> frames = { { 0xfffffffeu, 1'000'000, 1 },
		                         { 0xffffffffu, 34'000'000, 2 },
		                         { 0u, 67'000'000, 3 },
		                         { 2u, 134'000'000, 4 } }; // 1 skipped by the driver
	auto fake =
	        std::make_unique<FakeV4l2>(std::vector<std::uint32_t> { fourcc('N', 'V', '1', '2'),
	                                                                kFourccYuyv, kFourccMjpeg },
	                                   frames);
	FakeV4l2 *device = fake.get();
	auto source = makeV4l2Source(config(), std::move(fake));
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	EXPECT_TRUE(device->streaming);
	EXPECT_EQ(device->allocated, 4);
	std::vector<std::uint64_t> sequences;
	for (const auto &f : frames) {
		auto frame = (*source)->next();
		ASSERT_TRUE(frame) << frame.error().message;
		ASSERT_TRUE(*frame);
		EXPECT_EQ((*frame)->deviceNs, f.timestampNs);
		sequences.push_back((*frame)->sequence);
		// YUYV halves the chroma: close, not equal.
		EXPECT_LT(meanDifference((*frame)->mat(), picture(f.seed)), 6.0);
		EXPECT_EQ(device->outstanding, 0); // the buffer went back to the driver
	}
	const std::uint64_t first = 0xfffffffeull;
	EXPECT_EQ(sequences,
	          (std::vector<std::uint64_t> { first, first + 1, first + 2, first + 4 }));
	// Then the device goes quiet: after timeout_ms the camera is lost.
	auto lost = (*source)->next();
	ASSERT_FALSE(lost);
	EXPECT_EQ(lost.error().code, ErrorCode::IoError);
	EXPECT_NE(lost.error().message.find("device lost"), std::string::npos)
	        << lost.error().message;
	EXPECT_NE(lost.error().message.find("/dev/fake0"), std::string::npos);
}

TEST(V4l2, DecodesMjpegIntoTheRigFormat)
{
	auto fake = std::make_unique<FakeV4l2>(std::vector<std::uint32_t> { kFourccMjpeg },
	                                       std::deque<FakeFrame> { { 7, 5, 9 } });
	auto source = makeV4l2Source(config(PixelFormat::Mono8), std::move(fake));
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	auto frame = (*source)->next();
	ASSERT_TRUE(frame && *frame);
	cv::Mat grey;
	cv::cvtColor(picture(9), grey, cv::COLOR_BGR2GRAY);
	EXPECT_LT(meanDifference((*frame)->mat(), grey), 4.0);
	EXPECT_EQ((*frame)->sequence, 7u);
}

TEST(V4l2, CorruptBuffersBecomeSequenceGaps)
{
	std::deque<FakeFrame> frames = { { 10, 1, 1 }, { 11, 2, 2, true }, { 12, 3, 3 } };
	auto source = makeV4l2Source(
	        config(),
	        std::make_unique<FakeV4l2>(std::vector<std::uint32_t> { kFourccYuyv }, frames));
	ASSERT_TRUE(source);
	ASSERT_TRUE((*source)->start());
	auto a = (*source)->next();
	auto b = (*source)->next();
	ASSERT_TRUE(a && *a && b && *b);
	EXPECT_EQ((*a)->sequence, 10u);
	EXPECT_EQ((*b)->sequence, 12u);
}

TEST(V4l2, RefusesWhatItCannotDeliver)
{
	auto nv12 = makeV4l2Source(
	        config(), std::make_unique<FakeV4l2>(
	                          std::vector<std::uint32_t> { fourcc('N', 'V', '1', '2') },
	                          std::deque<FakeFrame> {}));
	ASSERT_FALSE(nv12);
	EXPECT_NE(nv12.error().message.find("it offers: NV12"), std::string::npos)
	        << nv12.error().message;
	auto fake = std::make_unique<FakeV4l2>(std::vector<std::uint32_t> { kFourccYuyv },
	                                       std::deque<FakeFrame> {});
	fake->widthSkew = 16;
	auto skewed = makeV4l2Source(config(), std::move(fake));
	ASSERT_FALSE(skewed);
	EXPECT_NE(skewed.error().message.find("the device set YUYV 80x48"), std::string::npos)
	        << skewed.error().message;
}

TEST(V4l2, AMissingDeviceIsACleanError)
{
	CameraConfig c = config();
	c.device = "/dev/video-timeslice-missing";
	auto source = openSource(c);
	ASSERT_FALSE(source);
	EXPECT_EQ(source.error().code, ErrorCode::NotFound);
	EXPECT_NE(source.error().message.find("/dev/video-timeslice-missing: no such V4L2 device"),
	          std::string::npos)
	        << source.error().message;
	auto notVideo = openV4l2Device("/dev/null");
	ASSERT_FALSE(notVideo);
	EXPECT_NE(notVideo.error().message.find("/dev/null"), std::string::npos);
	auto backend = createBackend("v4l2");
	ASSERT_TRUE(backend);
	EXPECT_TRUE((*backend)->enumerate()); // no devices here is not an error
}

#else

TEST(V4l2, NotBuilt)
{
	GTEST_SKIP() << "this build has no v4l2 backend (linux/videodev2.h not found)";
}

#endif
