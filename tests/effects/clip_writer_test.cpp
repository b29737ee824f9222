// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The clip writers: every format read back by an independent reader (the
// ffmpeg and ffprobe tools for MP4, MOV and MKV; OpenImageIO for the image
// sequences) for codec, profile, pixel format, size, rate, frame count,
// timestamps, metadata and pixels; the click track's clicks found where they
// were put; and the failures (existing output, unwritable folder, full
// disk, abandoned writer, wrong frames) leaving nothing half-written.
#include "timeslice/effects/clip_writer.h"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sys/resource.h>
#include <unistd.h>

#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice;
using namespace timeslice::effects;
using core::ErrorCode;

namespace {

bool haveFfmpegTools()
{
	static const bool have = std::system("ffmpeg -version >/dev/null 2>&1") == 0 &&
	                         std::system("ffprobe -version >/dev/null 2>&1") == 0;
	return have;
}

std::string quoted(const fs::path &path)
{
	// Appended piece by piece: GCC 12 reports a false -Wrestrict for "'" + string.
	std::string text(1, '\'');
	text += path.string();
	text += '\'';
	return text;
}

/// Frame \p i of a moving test pattern: a window moving 3 pixels per frame
/// across a wider smooth colour texture with shapes, plus a bright bar that
/// walks down. The texture is blurred (sigma 1.5 px), as a lens and a
/// demosaicing blur a camera's image: colour edges one pixel wide would
/// measure 4:2:0 and 4:2:2 chroma subsampling rather than the encoders.
cv::Mat movingPattern(cv::Size size, int i)
{
	constexpr int kTravel = 96;
	static cv::Mat base;
	if (base.rows != size.height || base.cols != size.width + kTravel) {
		base = test::texturedImage({ size.width + kTravel, size.height }, 11, 8);
		cv::GaussianBlur(base, base, cv::Size(0, 0), 1.5);
	}
	const int x = (3 * i) % kTravel;
	cv::Mat out = base.colRange(x, x + size.width).clone();
	const int y = (2 * i) % std::max(1, size.height - 4);
	out.rowRange(y, y + 3).setTo(cv::Scalar(240, 250, 230));
	return out;
}

/// The pattern as float, values between the 8-bit codes: (v + 0.3) / 256.
cv::Mat movingPatternFloat(cv::Size size, int i)
{
	cv::Mat f;
	movingPattern(size, i).convertTo(f, CV_32FC3, 1.0 / 256.0, 0.3 / 256.0);
	return f;
}

ClipSpec specOf(cv::Size size, FrameRate fps, int frames)
{
	ClipSpec spec;
	spec.size = size;
	spec.fps = fps;
	spec.frames = frames;
	return spec;
}

/// Writes \p frames to \p output; asserts every step.
void writeClip(const fs::path &output, const ClipSpec &spec, const std::vector<cv::Mat> &frames,
               const AudioClip *audio = nullptr)
{
	auto writer = openClipWriter(output, spec, audio);
	ASSERT_TRUE(writer) << writer.error().message;
	for (const cv::Mat &frame : frames) {
		auto ok = (*writer)->write(frame);
		ASSERT_TRUE(ok) << ok.error().message;
	}
	EXPECT_EQ((*writer)->framesWritten(), static_cast<int>(frames.size()));
	auto done = (*writer)->finish();
	ASSERT_TRUE(done) << done.error().message;
}

std::vector<cv::Mat> patternFrames(cv::Size size, int n, bool asFloat = false)
{
	std::vector<cv::Mat> frames;
	for (int i = 0; i < n; ++i)
		frames.push_back(asFloat ? movingPatternFloat(size, i) : movingPattern(size, i));
	return frames;
}

/// ffprobe's streams and format of \p clip, frames counted by decoding.
nlohmann::json probe(const fs::path &clip)
{
	const auto run = test::runShell("ffprobe -v error -count_frames -show_streams -show_format "
	                                "-of json " +
	                                        quoted(clip),
	                                true);
	EXPECT_EQ(run.exitCode, 0) << run.output;
	return nlohmann::json::parse(run.output, nullptr, false);
}

const nlohmann::json &streamOf(const nlohmann::json &probed, const std::string &type)
{
	static const nlohmann::json none;
	for (const auto &s : probed["streams"])
		if (s.value("codec_type", "") == type)
			return s;
	return none;
}

/// The presentation times of \p clip's video frames, in its stream's time
/// base units, sorted; \p timeBase receives that time base ("1/12800").
std::vector<std::int64_t> framePts(const fs::path &clip, std::string &timeBase)
{
	const auto run = test::runShell("ffprobe -v error -select_streams v:0 -show_entries "
	                                "stream=time_base:frame=pts -of json " +
	                                        quoted(clip),
	                                true);
	EXPECT_EQ(run.exitCode, 0) << run.output;
	const auto j = nlohmann::json::parse(run.output, nullptr, false);
	std::vector<std::int64_t> pts;
	for (const auto &f : j["frames"])
		pts.push_back(f.value("pts", std::int64_t { -1 }));
	std::sort(pts.begin(), pts.end());
	timeBase = j["streams"][0].value("time_base", "");
	return pts;
}

/// Every video frame of \p clip as ffmpeg decodes and converts it to
/// \p pixFmt (bgr24 -> CV_8UC3, bgr48le -> CV_16UC3). The conversion
/// interpolates chroma, rounds, and places chroma where the streams' tag
/// (chroma_location "left") says: co-sited with the even columns, between
/// rows for 4:2:0. libswscale's defaults do none of this (they assume
/// centred chroma), which alone costs 4:2:2 about 15 dB on this pattern.
std::vector<cv::Mat> decodeFrames(const fs::path &clip, cv::Size size, const std::string &pixFmt,
                                  const fs::path &scratch)
{
	const bool is420 = clip.extension() == ".mp4";
	const fs::path raw = scratch / "decoded.raw";
	const int type = pixFmt == "bgr24" ? CV_8UC3 : CV_16UC3;
	EXPECT_EQ(std::system(("ffmpeg -v error -y -i " + quoted(clip) +
	                       " -map 0:v:0 -fps_mode passthrough -vf "
	                       "scale=in_h_chr_pos=0:in_v_chr_pos=" +
	                       (is420 ? "128" : "0") +
	                       ":flags=bicubic+accurate_rnd+full_chroma_int,format=" + pixFmt +
	                       " -f rawvideo " + quoted(raw) + " </dev/null")
	                              .c_str()),
	          0);
	std::ifstream in(raw, std::ios::binary);
	std::vector<cv::Mat> frames;
	for (;;) {
		cv::Mat f(size, type);
		if (!in.read(reinterpret_cast<char *>(f.data),
		             static_cast<std::streamsize>(f.total() * f.elemSize())))
			break;
		frames.push_back(f);
	}
	fs::remove(raw);
	return frames;
}

/// The first audio stream of \p clip decoded to interleaved float.
std::vector<float> decodeAudio(const fs::path &clip, const fs::path &scratch)
{
	const fs::path raw = scratch / "decoded.f32";
	EXPECT_EQ(std::system(("ffmpeg -v error -y -i " + quoted(clip) +
	                       " -map 0:a:0 -c:a pcm_f32le -f f32le " + quoted(raw) + " </dev/null")
	                              .c_str()),
	          0);
	std::ifstream in(raw, std::ios::binary);
	std::vector<float> samples;
	float x;
	while (in.read(reinterpret_cast<char *>(&x), sizeof(x)))
		samples.push_back(x);
	fs::remove(raw);
	return samples;
}

/// "a/b" as a number.
double ratio(const std::string &text)
{
	const auto slash = text.find('/');
	if (slash == std::string::npos)
		return std::atof(text.c_str());
	return std::atof(text.substr(0, slash).c_str()) / std::atof(text.substr(slash + 1).c_str());
}

std::vector<std::string> dirListing(const fs::path &dir)
{
	std::vector<std::string> names;
	for (const auto &entry : fs::directory_iterator(dir))
		names.push_back(entry.path().filename().string());
	std::sort(names.begin(), names.end());
	return names;
}

/// Reads \p path through OpenImageIO as \p type (the file's spec in \p spec).
cv::Mat readImage(const fs::path &path, OIIO::TypeDesc type, int cvType, OIIO::ImageSpec &spec)
{
	auto in = OIIO::ImageInput::open(path.string());
	EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
	if (!in)
		return {};
	spec = in->spec();
	cv::Mat image(spec.height, spec.width, cvType);
	EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, type, image.data)) << in->geterror();
	return image;
}

class ClipWriterTest : public test::ScratchDirTest
{
protected:
	void requireVideo(ClipFormat format)
	{
		if (!clipFormatAvailable(format))
			GTEST_SKIP() << clipFormatName(format) << " is not in this build";
		if (!haveFfmpegTools())
			GTEST_SKIP()
			        << "the ffmpeg and ffprobe tools are not installed to read back";
	}
};

const cv::Size kVideoSize(160, 90);
const cv::Size kImageSize(64, 48);

} // namespace

TEST(FrameRate, NumbersBecomeExactFractions)
{
	EXPECT_EQ(FrameRate(25.0), FrameRate(25, 1));
	EXPECT_EQ(FrameRate(50.0), FrameRate(50, 1));
	EXPECT_EQ(FrameRate(23.976), FrameRate(24000, 1001));
	EXPECT_EQ(FrameRate(23.98), FrameRate(24000, 1001));
	EXPECT_EQ(FrameRate(24000.0 / 1001.0), FrameRate(24000, 1001));
	EXPECT_EQ(FrameRate(29.97), FrameRate(30000, 1001));
	EXPECT_EQ(FrameRate(59.94), FrameRate(60000, 1001));
	EXPECT_EQ(FrameRate(12.5), FrameRate(25, 2));
	EXPECT_EQ(FrameRate(0.5), FrameRate(1, 2));
	EXPECT_EQ(FrameRate(0.0).num, 0);
	EXPECT_EQ(FrameRate(-24.0).num, 0);
	EXPECT_EQ(FrameRate(std::nan("")).num, 0);
	EXPECT_DOUBLE_EQ(FrameRate(30000, 1001).value(), 30000.0 / 1001.0);
}

TEST(ClipNames, FormatsPatternsAndSidecars)
{
	EXPECT_EQ(clipFormatOf("out/clip.mp4").value(), ClipFormat::Mp4H264);
	EXPECT_EQ(clipFormatOf("clip.MOV").value(), ClipFormat::MovProRes);
	EXPECT_EQ(clipFormatOf("clip.mkv").value(), ClipFormat::MkvFfv1);
	EXPECT_EQ(clipFormatOf("dir/%04d.exr").value(), ClipFormat::ExrSequence);
	EXPECT_EQ(clipFormatOf("shot_%05d.dpx").value(), ClipFormat::DpxSequence);
	EXPECT_EQ(clipFormatOf("f%d.tiff").value(), ClipFormat::TiffSequence);
	EXPECT_EQ(clipFormatOf("f%03d.tif").value(), ClipFormat::TiffSequence);
	EXPECT_EQ(clipFormatOf("f%02d.png").value(), ClipFormat::PngSequence);
	for (const char *bad :
	     { "shot.exr", "clip%04d.mp4", "clip.avi", "a%04d_%04d.png", "a%00d.png", "a%4d.png",
	       "a%04x.png", "a%%04d.png", "d%d/%04d.exr" }) {
		auto format = clipFormatOf(bad);
		ASSERT_FALSE(format) << bad;
		EXPECT_EQ(format.error().code, ErrorCode::InvalidArgument);
		EXPECT_NE(format.error().message.find(bad), std::string::npos)
		        << format.error().message;
	}
	EXPECT_EQ(sequenceFramePath("dir/shot_%05d.dpx", 7).value(),
	          fs::path("dir/shot_00007.dpx"));
	EXPECT_EQ(sequenceFramePath("%d.png", 12).value(), fs::path("12.png"));
	EXPECT_EQ(sequenceFramePath("%02d.png", 123).value(), fs::path("123.png"));
	EXPECT_FALSE(sequenceFramePath("clip.mp4", 1));
	EXPECT_FALSE(sequenceFramePath("%04d.exr", -1));
	EXPECT_EQ(sidecarPath("out/clip.mp4"), fs::path("out/clip.mp4.json"));
	EXPECT_EQ(sidecarPath("shots/take3_%04d.exr"), fs::path("shots/take3.exr.json"));
	EXPECT_EQ(sidecarPath("shots/%04d.exr"), fs::path("shots/frames.exr.json"));
	EXPECT_EQ(sidecarPath("a.%04d_beauty.png"), fs::path("a_beauty.png.json"));
}

TEST(ClipSpec, ValidateNamesEveryBadField)
{
	ClipSpec spec = specOf({ 64, 48 }, 25, 0);
	EXPECT_EQ(spec.validate().validity, core::Validity::Valid);
	spec.size = { 0, 48 };
	spec.fps = FrameRate(0, 1);
	spec.crf = 52;
	spec.preset = "fastest";
	spec.threads = 0;
	spec.frames = -1;
	spec.firstFrame = -2;
	spec.metadata[""] = "x";
	const core::Validation v = spec.validate();
	EXPECT_EQ(v.validity, core::Validity::Invalid);
	for (const char *field :
	     { "size", "fps", "crf", "preset", "threads", "frames", "firstFrame", "metadata" })
		EXPECT_NE(v.message.find(field), std::string::npos) << field << ": " << v.message;
	spec = specOf({ 64, 48 }, 1200, 0);
	EXPECT_FALSE(spec.validate().ok());
}

TEST_F(ClipWriterTest, Mp4IsH264WithItsRateFramesMetadataAndQuality)
{
	requireVideo(ClipFormat::Mp4H264);
	const fs::path out = dir_ / "clip.mp4";
	ClipSpec spec = specOf(kVideoSize, 25, 20);
	spec.metadata["timeslice:shot"] = R"({"shot":"orbit","cameras":[1,2,3]})";
	spec.metadata["title"] = "bullet time";
	const auto frames = patternFrames(kVideoSize, 20);
	ASSERT_NO_FATAL_FAILURE(writeClip(out, spec, frames));
	EXPECT_EQ(dirListing(dir_), std::vector<std::string> { "clip.mp4" });

	const auto probed = probe(out);
	const auto &v = streamOf(probed, "video");
	EXPECT_EQ(v.value("codec_name", ""), "h264");
	EXPECT_EQ(v.value("pix_fmt", ""), "yuv420p");
	EXPECT_EQ(v.value("width", 0), 160);
	EXPECT_EQ(v.value("height", 0), 90);
	EXPECT_EQ(v.value("r_frame_rate", ""), "25/1");
	EXPECT_EQ(v.value("avg_frame_rate", ""), "25/1");
	EXPECT_EQ(v.value("nb_read_frames", ""), "20");
	EXPECT_EQ(v.value("color_space", ""), "bt709");
	EXPECT_EQ(v.value("color_range", ""), "tv");
	EXPECT_EQ(v.value("chroma_location", ""), "left");
	const auto &tags = probed["format"]["tags"];
	EXPECT_EQ(tags.value("timeslice:shot", ""), spec.metadata["timeslice:shot"]);
	EXPECT_EQ(tags.value("title", ""), "bullet time");
	EXPECT_EQ(streamOf(probed, "audio"), nlohmann::json());

	// CRF 18 loses a little; over the clip more than 35 dB. The measure
	// is in RGB, where 4:2:0 chroma errors weigh more than in Y'.
	const auto decoded = decodeFrames(out, kVideoSize, "bgr24", dir_);
	ASSERT_EQ(decoded.size(), frames.size());
	double squared = 0;
	for (std::size_t i = 0; i < frames.size(); ++i) {
		const double psnr = cv::PSNR(frames[i], decoded[i]);
		EXPECT_GT(psnr, 33.0) << "frame " << i;
		squared += std::pow(cv::norm(frames[i], decoded[i], cv::NORM_L2), 2);
	}
	const double clipPsnr =
	        10 * std::log10(255.0 * 255.0 * frames.size() * frames[0].total() * 3 / squared);
	std::printf("[ psnr     ] H.264 CRF 18: %.2f dB over the clip\n", clipPsnr);
	EXPECT_GT(clipPsnr, 35.0);

	// CRF 0 codes losslessly: what is left is the colour conversion and
	// 4:2:0, 39.6 dB at worst here (a wrong matrix, range or chroma siting
	// costs 5 to 10 dB).
	const fs::path lossless = dir_ / "lossless.mp4";
	spec.crf = 0;
	ASSERT_NO_FATAL_FAILURE(writeClip(lossless, spec, frames));
	const auto exact = decodeFrames(lossless, kVideoSize, "bgr24", dir_);
	ASSERT_EQ(exact.size(), frames.size());
	for (std::size_t i = 0; i < frames.size(); ++i)
		EXPECT_GT(cv::PSNR(frames[i], exact[i]), 38.0) << "frame " << i;
}

TEST_F(ClipWriterTest, MovIsProRes422HqTenBit)
{
	requireVideo(ClipFormat::MovProRes);
	const fs::path out = dir_ / "clip.mov";
	ClipSpec spec = specOf(kVideoSize, FrameRate(24000, 1001), 0); // length not announced
	spec.metadata["timeslice:shot"] = R"({"shot":"freeze"})";
	const auto frames = patternFrames(kVideoSize, 12, true);
	ASSERT_NO_FATAL_FAILURE(writeClip(out, spec, frames));

	const auto probed = probe(out);
	const auto &v = streamOf(probed, "video");
	EXPECT_EQ(v.value("codec_name", ""), "prores");
	EXPECT_EQ(v.value("profile", ""), "HQ");
	EXPECT_EQ(v.value("codec_tag_string", ""), "apch");
	EXPECT_EQ(v.value("pix_fmt", ""), "yuv422p10le");
	EXPECT_EQ(v.value("color_space", ""), "bt709");
	EXPECT_EQ(v.value("color_primaries", ""), "bt709");
	EXPECT_EQ(v.value("r_frame_rate", ""), "24000/1001");
	EXPECT_EQ(v.value("nb_read_frames", ""), "12");
	EXPECT_EQ(probed["format"]["tags"].value("timeslice:shot", ""), R"({"shot":"freeze"})");

	// 10-bit 4:2:2: compared at 16 bits with the float frames.
	const auto decoded = decodeFrames(out, kVideoSize, "bgr48le", dir_);
	ASSERT_EQ(decoded.size(), frames.size());
	for (std::size_t i = 0; i < frames.size(); ++i) {
		cv::Mat reference;
		frames[i].convertTo(reference, CV_16UC3, 65535.0);
		const double psnr = cv::PSNR(reference, decoded[i], 65535.0);
		EXPECT_GT(psnr, 40.0) << "frame " << i;
	}
}

TEST_F(ClipWriterTest, MkvIsLosslessFfv1)
{
	requireVideo(ClipFormat::MkvFfv1);
	const fs::path out8 = dir_ / "clip8.mkv";
	ClipSpec spec = specOf({ 63, 47 }, 50, 10); // odd sizes are fine here
	spec.metadata["timeslice:shot"] = "{}";
	const auto frames = patternFrames(spec.size, 10);
	ASSERT_NO_FATAL_FAILURE(writeClip(out8, spec, frames));
	const auto probed = probe(out8);
	const auto &v = streamOf(probed, "video");
	EXPECT_EQ(v.value("codec_name", ""), "ffv1");
	EXPECT_EQ(v.value("pix_fmt", ""), "bgr0");
	EXPECT_EQ(v.value("width", 0), 63);
	EXPECT_EQ(v.value("r_frame_rate", ""), "50/1");
	EXPECT_EQ(v.value("nb_read_frames", ""), "10");
	// Matroska's tag names are upper case.
	EXPECT_EQ(probed["format"]["tags"].value("TIMESLICE:SHOT", ""), "{}");
	const auto decoded = decodeFrames(out8, spec.size, "bgr24", dir_);
	ASSERT_EQ(decoded.size(), frames.size());
	for (std::size_t i = 0; i < frames.size(); ++i)
		EXPECT_EQ(cv::norm(frames[i], decoded[i], cv::NORM_INF), 0.0) << "frame " << i;

	// Float frames: 16-bit planes, exactly round(v * 65535).
	const fs::path out16 = dir_ / "clip16.mkv";
	const auto floats = patternFrames(spec.size, 10, true);
	ASSERT_NO_FATAL_FAILURE(writeClip(out16, spec, floats));
	EXPECT_EQ(streamOf(probe(out16), "video").value("pix_fmt", ""), "gbrp16le");
	const auto decoded16 = decodeFrames(out16, spec.size, "bgr48le", dir_);
	ASSERT_EQ(decoded16.size(), floats.size());
	for (std::size_t i = 0; i < floats.size(); ++i) {
		cv::Mat reference;
		floats[i].convertTo(reference, CV_16UC3, 65535.0);
		EXPECT_EQ(cv::norm(reference, decoded16[i], cv::NORM_INF), 0.0) << "frame " << i;
	}
}

TEST_F(ClipWriterTest, EveryFrameAtExactlyItsTimeAtEachRate)
{
	for (ClipFormat format :
	     { ClipFormat::Mp4H264, ClipFormat::MovProRes, ClipFormat::MkvFfv1 }) {
		requireVideo(format);
		const char *ext = format == ClipFormat::Mp4H264     ? "mp4"
		                  : format == ClipFormat::MovProRes ? "mov"
		                                                    : "mkv";
		for (FrameRate fps :
		     { FrameRate(24000, 1001), FrameRate(50, 1), FrameRate(25, 1) }) {
			SCOPED_TRACE(std::string(ext) + " at " + std::to_string(fps.num) + "/" +
			             std::to_string(fps.den));
			const fs::path out = dir_ / ("rate_" + std::to_string(fps.num) + "." + ext);
			const int n = 15;
			ASSERT_NO_FATAL_FAILURE(writeClip(out, specOf({ 64, 48 }, fps, n),
			                                  patternFrames({ 64, 48 }, n)));
			const auto probed = probe(out);
			const auto &v = streamOf(probed, "video");
			const std::string rate =
			        std::to_string(fps.num) + "/" + std::to_string(fps.den);
			EXPECT_EQ(v.value("r_frame_rate", ""), rate);
			EXPECT_EQ(v.value("avg_frame_rate", ""), rate);
			EXPECT_EQ(v.value("nb_read_frames", ""), std::to_string(n));
			std::string timeBase;
			const auto pts = framePts(out, timeBase);
			ASSERT_EQ(pts.size(), static_cast<std::size_t>(n));
			EXPECT_EQ(pts[0], 0) << "the first frame is at 0";
			const double tb = ratio(timeBase);
			for (int i = 0; i < n; ++i) {
				const double seconds = static_cast<double>(pts[i] - pts[0]) * tb;
				const double expected = i * static_cast<double>(fps.den) / fps.num;
				// MP4 and MOV: exact (the time scale is a multiple of
				// the rate); Matroska rounds to milliseconds.
				const double tolerance =
				        format == ClipFormat::MkvFfv1 ? 0.0005 + 1e-9 : 1e-9;
				EXPECT_NEAR(seconds, expected, tolerance) << "frame " << i;
			}
		}
	}
}

TEST_F(ClipWriterTest, SameFramesGiveTheSameBytes)
{
	for (ClipFormat format :
	     { ClipFormat::Mp4H264, ClipFormat::MovProRes, ClipFormat::MkvFfv1 }) {
		if (!clipFormatAvailable(format))
			GTEST_SKIP() << clipFormatName(format) << " is not in this build";
		const char *ext = format == ClipFormat::Mp4H264     ? "mp4"
		                  : format == ClipFormat::MovProRes ? "mov"
		                                                    : "mkv";
		const auto frames = patternFrames(kVideoSize, 12);
		ClipSpec spec = specOf(kVideoSize, 25, 12);
		spec.metadata["timeslice:shot"] = "{\"a\":1}";
		const fs::path a = dir_ / (std::string("a.") + ext),
		               b = dir_ / (std::string("b.") + ext);
		ASSERT_NO_FATAL_FAILURE(writeClip(a, spec, frames));
		// ProRes's and FFV1's slices do not depend on the thread count;
		// x264's frame threads do, so H.264 is compared at the same count.
		if (format != ClipFormat::Mp4H264)
			spec.threads = 5;
		ASSERT_NO_FATAL_FAILURE(writeClip(b, spec, frames));
		std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
		const std::string bytesA((std::istreambuf_iterator<char>(fa)), {});
		const std::string bytesB((std::istreambuf_iterator<char>(fb)), {});
		EXPECT_GT(bytesA.size(), 1000u) << ext;
		EXPECT_TRUE(bytesA == bytesB) << ext << ": two writes of the same frames differ";
	}
}

TEST_F(ClipWriterTest, ClickTrackLandsOnItsFrames)
{
	// 2 s at 25 fps, 48 kHz stereo: a click (three samples) every 0.5 s,
	// starting at 0.13 s; the right channel is the left at half level.
	const int rate = 48000, frames = 50;
	AudioClip audio;
	audio.sampleRate = rate;
	audio.channels = 2;
	audio.samples.assign(static_cast<std::size_t>(rate) * 2 * 2, 0.0f);
	std::vector<int> clicks;
	for (int k = 0; k < 4; ++k) {
		const int at = static_cast<int>(0.13 * rate) + k * rate / 2;
		clicks.push_back(at);
		for (int d = 0; d < 3; ++d) {
			const float x = d == 1 ? 0.9f : 0.45f;
			audio.samples[2 * static_cast<std::size_t>(at + d)] = x;
			audio.samples[2 * static_cast<std::size_t>(at + d) + 1] = x / 2;
		}
	}
	const auto images = patternFrames({ 64, 48 }, frames);
	for (ClipFormat format :
	     { ClipFormat::Mp4H264, ClipFormat::MovProRes, ClipFormat::MkvFfv1 }) {
		requireVideo(format);
		const char *ext = format == ClipFormat::Mp4H264     ? "mp4"
		                  : format == ClipFormat::MovProRes ? "mov"
		                                                    : "mkv";
		SCOPED_TRACE(ext);
		const fs::path out = dir_ / (std::string("clicks.") + ext);
		ASSERT_NO_FATAL_FAILURE(
		        writeClip(out, specOf({ 64, 48 }, 25, frames), images, &audio));
		const auto probed = probe(out);
		const auto &a = streamOf(probed, "audio");
		const auto &v = streamOf(probed, "video");
		EXPECT_EQ(a.value("codec_name", ""), format == ClipFormat::Mp4H264     ? "aac"
		                                     : format == ClipFormat::MovProRes ? "pcm_s24le"
		                                                                       : "flac");
		EXPECT_EQ(a.value("sample_rate", ""), "48000");
		EXPECT_EQ(a.value("channels", 0), 2);
		EXPECT_EQ(v.value("nb_read_frames", ""), "50");
		// Interleaved: along the file, the audio never runs more than half
		// a second ahead of or behind the video.
		const auto packets =
		        test::runShell("ffprobe -v error -show_entries "
		                       "packet=stream_index,pts_time,pos -of csv=p=0 " +
		                               quoted(out),
		                       true);
		std::vector<std::pair<long, std::pair<int, double>>> byPosition;
		std::istringstream lines(packets.output);
		for (std::string line; std::getline(lines, line);) {
			int stream = 0;
			double time = 0;
			long pos = 0;
			if (std::sscanf(line.c_str(), "%d,%lf,%ld", &stream, &time, &pos) == 3)
				byPosition.push_back({ pos, { stream, time } });
		}
		std::sort(byPosition.begin(), byPosition.end());
		ASSERT_GT(byPosition.size(), 60u);
		double last[2] = { -1, -1 }, apart = 0;
		for (const auto &[pos, packet] : byPosition) {
			last[packet.first] = std::max(last[packet.first], packet.second);
			if (last[0] >= 0 && last[1] >= 0)
				apart = std::max(apart, std::abs(last[0] - last[1]));
		}
		EXPECT_LT(apart, 0.5) << "audio and video are not interleaved";
		// Where the decoded audio starts on the video's clock.
		const double offset = std::atof(a.value("start_time", "0").c_str()) -
		                      std::atof(v.value("start_time", "0").c_str());
		const auto decoded = decodeAudio(out, dir_);
		ASSERT_GE(decoded.size(), audio.samples.size() * 99 / 100);
		for (std::size_t k = 0; k < clicks.size(); ++k) {
			// The loudest sample in the half second around the click.
			const std::size_t from =
			        static_cast<std::size_t>(clicks[k]) > 6000
			                ? static_cast<std::size_t>(clicks[k]) - 6000
			                : 0;
			std::size_t best = from;
			for (std::size_t i = from; i < from + 18000 && 2 * i < decoded.size(); ++i)
				if (std::abs(decoded[2 * i]) > std::abs(decoded[2 * best]))
					best = i;
			const double found = offset + static_cast<double>(best) / rate;
			const double expected = static_cast<double>(clicks[k] + 1) / rate;
			std::printf(
			        "[ clicks   ] %s click %zu at %.5f s, found at %.5f s (%+.2f ms)\n",
			        ext, k, expected, found, (found - expected) * 1e3);
			EXPECT_NEAR(found, expected, 1.0 / 25) << "click " << k;
			// Tighter than a frame: AAC's 1024 priming samples (21 ms)
			// are taken off by MP4's edit list.
			EXPECT_NEAR(found, expected, 0.002) << "click " << k;
		}
		if (format != ClipFormat::Mp4H264) {
			// PCM and FLAC: the samples themselves, to 24 bits.
			ASSERT_EQ(decoded.size(), audio.samples.size());
			double worst = 0;
			for (std::size_t i = 0; i < decoded.size(); ++i)
				worst = std::max(worst, std::abs(static_cast<double>(decoded[i]) -
				                                 audio.samples[i]));
			EXPECT_LT(worst, 1.0 / 8388607.0);
		}
	}
}

TEST_F(ClipWriterTest, AudioMustMatchTheVideosDuration)
{
	requireVideo(ClipFormat::MkvFfv1);
	AudioClip audio;
	audio.sampleRate = 48000;
	audio.channels = 1;
	audio.samples.assign(48000, 0.0f); // 1 s
	const fs::path out = dir_ / "a.mkv";
	// Announced: 2 s of video, refused when opening.
	auto refused = openClipWriter(out, specOf({ 64, 48 }, 25, 50), &audio);
	ASSERT_FALSE(refused);
	EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(refused.error().message.find("a.mkv"), std::string::npos);
	// One frame's difference is accepted.
	auto near = openClipWriter(out, specOf({ 64, 48 }, 25, 26), &audio);
	EXPECT_TRUE(near) << near.error().message;
	near->reset();
	// Not announced: refused by finish(), nothing left.
	auto writer = openClipWriter(out, specOf({ 64, 48 }, 25, 0), &audio);
	ASSERT_TRUE(writer) << writer.error().message;
	for (int i = 0; i < 40; ++i)
		ASSERT_TRUE((*writer)->write(movingPattern({ 64, 48 }, i)));
	auto done = (*writer)->finish();
	ASSERT_FALSE(done);
	EXPECT_EQ(done.error().code, ErrorCode::InvalidArgument);
	EXPECT_TRUE(dirListing(dir_).empty());
	AudioClip bad = audio;
	bad.samples.push_back(0.0f);
	bad.channels = 2; // an odd count of samples for two channels
	EXPECT_FALSE(openClipWriter(out, specOf({ 64, 48 }, 25, 0), &bad));
	bad.channels = 9;
	EXPECT_FALSE(openClipWriter(out, specOf({ 64, 48 }, 25, 0), &bad));
	AudioClip odd = audio;
	odd.sampleRate = 44000; // not an AAC rate
	if (clipFormatAvailable(ClipFormat::Mp4H264)) {
		auto aac = openClipWriter(dir_ / "a.mp4", specOf({ 64, 48 }, 25, 0), &odd);
		ASSERT_FALSE(aac);
		EXPECT_EQ(aac.error().code, ErrorCode::InvalidArgument);
	}
	auto sequence = openClipWriter(dir_ / "%04d.png", specOf({ 64, 48 }, 25, 0), &audio);
	ASSERT_FALSE(sequence);
	EXPECT_EQ(sequence.error().code, ErrorCode::Unsupported);
	EXPECT_TRUE(dirListing(dir_).empty());
}

TEST_F(ClipWriterTest, ExrSequenceKeepsFloatsAsHalfWithMetadata)
{
	const fs::path pattern = dir_ / "shot_%04d.exr";
	ClipSpec spec = specOf(kImageSize, FrameRate(24000, 1001), 10);
	spec.metadata["timeslice:shot"] = R"({"shot":"orbit","frames":10})";
	auto frames = patternFrames(kImageSize, 10, true);
	frames[3].at<cv::Vec3f>(0, 0) = cv::Vec3f(1.75f, -0.5f, 3.0f); // kept, not clipped
	ASSERT_NO_FATAL_FAILURE(writeClip(pattern, spec, frames));
	const auto names = dirListing(dir_);
	ASSERT_EQ(names.size(), 10u);
	EXPECT_EQ(names.front(), "shot_0001.exr");
	EXPECT_EQ(names.back(), "shot_0010.exr");
	for (int i = 0; i < 10; ++i) {
		OIIO::ImageSpec file;
		const cv::Mat rgb = readImage(sequenceFramePath(pattern, i + 1).value(),
		                              OIIO::TypeDesc::FLOAT, CV_32FC3, file);
		EXPECT_EQ(file.format, OIIO::TypeDesc::HALF);
		ASSERT_EQ(file.nchannels, 3);
		EXPECT_EQ(file.channel_name(0), "R");
		EXPECT_EQ(file.channel_name(2), "B");
		EXPECT_EQ(file.width, 64);
		EXPECT_EQ(file.height, 48);
		EXPECT_EQ(file.get_string_attribute("timeslice:shot"),
		          spec.metadata["timeslice:shot"]);
		EXPECT_EQ(file.get_string_attribute("compression"), "zip");
		const OIIO::ParamValue *fps = file.find_attribute("FramesPerSecond");
		ASSERT_NE(fps, nullptr);
		ASSERT_EQ(fps->type(), OIIO::TypeRational);
		EXPECT_EQ(static_cast<const int *>(fps->data())[0], 24000);
		EXPECT_EQ(static_cast<const int *>(fps->data())[1], 1001);
		cv::Mat bgr;
		cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
		// Half keeps 11 significant bits: relative error at most 2^-11.
		cv::Mat diff = cv::abs(bgr - frames[static_cast<std::size_t>(i)]);
		cv::Mat bound = cv::abs(frames[static_cast<std::size_t>(i)]) * (1.0 / 2048.0);
		const cv::Mat outside = diff > bound + 1e-7;
		EXPECT_EQ(cv::countNonZero(outside.reshape(1)), 0) << "frame " << i;
	}
	OIIO::ImageSpec file;
	const cv::Mat f3 = readImage(dir_ / "shot_0004.exr", OIIO::TypeDesc::FLOAT, CV_32FC3, file);
	EXPECT_EQ(f3.at<cv::Vec3f>(0, 0), cv::Vec3f(3.0f, -0.5f, 1.75f)); // R, G, B
}

TEST_F(ClipWriterTest, DpxSequenceIsTenBit)
{
	const fs::path pattern = dir_ / "plate.%05d.dpx";
	ClipSpec spec = specOf(kImageSize, 25, 0);
	spec.firstFrame = 100;
	const auto floats = patternFrames(kImageSize, 4, true);
	ASSERT_NO_FATAL_FAILURE(writeClip(pattern, spec, floats));
	EXPECT_EQ(dirListing(dir_),
	          (std::vector<std::string> { "plate.00100.dpx", "plate.00101.dpx",
	                                      "plate.00102.dpx", "plate.00103.dpx" }));
	for (int i = 0; i < 4; ++i) {
		OIIO::ImageSpec file;
		const cv::Mat rgb = readImage(sequenceFramePath(pattern, 100 + i).value(),
		                              OIIO::TypeDesc::UINT16, CV_16UC3, file);
		EXPECT_EQ(file.format, OIIO::TypeDesc::UINT16);
		EXPECT_EQ(file.get_int_attribute("oiio:BitsPerSample"), 10);
		EXPECT_EQ(file.nchannels, 3);
		cv::Mat codes, expected;
		cv::cvtColor(rgb, codes, cv::COLOR_RGB2BGR);
		codes.convertTo(codes, CV_32SC3, 1.0 / 64.0, -0.49); // the top 10 bits
		floats[static_cast<std::size_t>(i)].convertTo(expected, CV_32SC3, 1023.0);
		EXPECT_EQ(cv::norm(codes, expected, cv::NORM_INF), 0.0) << "frame " << i;
	}
	// 8-bit frames: q = round(v * 1023 / 255).
	const fs::path pattern8 = dir_ / "b%d.dpx";
	const auto bytes = patternFrames(kImageSize, 1);
	ASSERT_NO_FATAL_FAILURE(writeClip(pattern8, specOf(kImageSize, 25, 1), bytes));
	OIIO::ImageSpec file;
	const cv::Mat rgb = readImage(dir_ / "b1.dpx", OIIO::TypeDesc::UINT16, CV_16UC3, file);
	cv::Mat codes, expected;
	cv::cvtColor(rgb, codes, cv::COLOR_RGB2BGR);
	codes.convertTo(codes, CV_32SC3, 1.0 / 64.0, -0.49);
	bytes[0].convertTo(expected, CV_32SC3, 1023.0 / 255.0);
	EXPECT_EQ(cv::norm(codes, expected, cv::NORM_INF), 0.0);
}

TEST_F(ClipWriterTest, TiffSequenceIsSixteenBit)
{
	const fs::path pattern = dir_ / "t_%03d.tif";
	const auto floats = patternFrames(kImageSize, 3, true);
	ASSERT_NO_FATAL_FAILURE(writeClip(pattern, specOf(kImageSize, 25, 3), floats));
	EXPECT_EQ(dirListing(dir_),
	          (std::vector<std::string> { "t_001.tif", "t_002.tif", "t_003.tif" }));
	for (int i = 0; i < 3; ++i) {
		OIIO::ImageSpec file;
		const cv::Mat rgb = readImage(sequenceFramePath(pattern, i + 1).value(),
		                              OIIO::TypeDesc::UINT16, CV_16UC3, file);
		EXPECT_EQ(file.format, OIIO::TypeDesc::UINT16);
		EXPECT_EQ(file.get_int_attribute("oiio:BitsPerSample"), 16);
		EXPECT_EQ(file.nchannels, 3);
		cv::Mat bgr, expected;
		cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
		floats[static_cast<std::size_t>(i)].convertTo(expected, CV_16UC3, 65535.0);
		EXPECT_EQ(cv::norm(bgr, expected, cv::NORM_INF), 0.0) << "frame " << i;
	}
}

TEST_F(ClipWriterTest, PngSequenceIsEightBitOrSixteenForFloat)
{
	ClipSpec spec = specOf(kImageSize, 25, 0);
	spec.firstFrame = 0;
	spec.metadata["timeslice:shot"] = "{\"png\":true}";
	const auto bytes = patternFrames(kImageSize, 3);
	ASSERT_NO_FATAL_FAILURE(writeClip(dir_ / "p%d.png", spec, bytes));
	const auto floats = patternFrames(kImageSize, 2, true);
	ASSERT_NO_FATAL_FAILURE(writeClip(dir_ / "f%02d.png", spec, floats));
	EXPECT_EQ(dirListing(dir_), (std::vector<std::string> { "f00.png", "f01.png", "p0.png",
	                                                        "p1.png", "p2.png" }));
	for (int i = 0; i < 3; ++i) {
		OIIO::ImageSpec file;
		const cv::Mat rgb = readImage(dir_ / ("p" + std::to_string(i) + ".png"),
		                              OIIO::TypeDesc::UINT8, CV_8UC3, file);
		EXPECT_EQ(file.format, OIIO::TypeDesc::UINT8);
		EXPECT_EQ(file.get_string_attribute("timeslice:shot"), "{\"png\":true}");
		cv::Mat bgr;
		cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
		EXPECT_EQ(cv::norm(bgr, bytes[static_cast<std::size_t>(i)], cv::NORM_INF), 0.0);
	}
	for (int i = 0; i < 2; ++i) {
		OIIO::ImageSpec file;
		const cv::Mat rgb = readImage(dir_ / ("f0" + std::to_string(i) + ".png"),
		                              OIIO::TypeDesc::UINT16, CV_16UC3, file);
		EXPECT_EQ(file.format, OIIO::TypeDesc::UINT16);
		cv::Mat bgr, expected;
		cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
		floats[static_cast<std::size_t>(i)].convertTo(expected, CV_16UC3, 65535.0);
		EXPECT_EQ(cv::norm(bgr, expected, cv::NORM_INF), 0.0);
	}
}

TEST_F(ClipWriterTest, ExistingOutputIsRefusedAndKept)
{
	const std::vector<fs::path> outputs = { dir_ / "clip.mp4", dir_ / "clip.mov",
		                                dir_ / "clip.mkv" };
	for (const fs::path &out : outputs) {
		std::ofstream(out) << "precious";
		auto writer = openClipWriter(out, specOf(kVideoSize, 25, 0));
		if (!clipFormatAvailable(clipFormatOf(out).value()))
			continue;
		ASSERT_FALSE(writer) << out;
		EXPECT_EQ(writer.error().code, ErrorCode::InvalidArgument);
		EXPECT_NE(writer.error().message.find(out.string()), std::string::npos)
		        << writer.error().message;
	}
	// A sequence of announced length: any of its names.
	std::ofstream(dir_ / "s_0003.png") << "precious";
	auto sequence = openClipWriter(dir_ / "s_%04d.png", specOf(kImageSize, 25, 5));
	ASSERT_FALSE(sequence);
	EXPECT_NE(sequence.error().message.find("s_0003.png"), std::string::npos)
	        << sequence.error().message;
	// Not announced: found when that frame comes, and everything goes.
	auto writer = openClipWriter(dir_ / "s_%04d.png", specOf(kImageSize, 25, 0));
	ASSERT_TRUE(writer) << writer.error().message;
	ASSERT_TRUE((*writer)->write(movingPattern(kImageSize, 0)));
	ASSERT_TRUE((*writer)->write(movingPattern(kImageSize, 1)));
	auto third = (*writer)->write(movingPattern(kImageSize, 2));
	ASSERT_FALSE(third);
	EXPECT_NE(third.error().message.find("s_0003.png"), std::string::npos);
	EXPECT_FALSE((*writer)->write(movingPattern(kImageSize, 3)));
	EXPECT_FALSE((*writer)->finish());
	writer->reset();
	const std::vector<std::string> expected = { "clip.mkv", "clip.mov", "clip.mp4",
		                                    "s_0003.png" };
	EXPECT_EQ(dirListing(dir_), expected);
	for (const char *name : { "clip.mp4", "clip.mov", "clip.mkv", "s_0003.png" }) {
		std::ifstream in(dir_ / name);
		std::string text;
		in >> text;
		EXPECT_EQ(text, "precious") << name;
	}
	// overwrite replaces.
	ClipSpec spec = specOf(kImageSize, 25, 5);
	spec.overwrite = true;
	ASSERT_NO_FATAL_FAILURE(writeClip(dir_ / "s_%04d.png", spec, patternFrames(kImageSize, 5)));
	EXPECT_GT(fs::file_size(dir_ / "s_0003.png"), 100u);
	if (clipFormatAvailable(ClipFormat::MkvFfv1)) {
		ClipSpec video = specOf(kVideoSize, 25, 2);
		video.overwrite = true;
		ASSERT_NO_FATAL_FAILURE(
		        writeClip(dir_ / "clip.mkv", video, patternFrames(kVideoSize, 2)));
		EXPECT_GT(fs::file_size(dir_ / "clip.mkv"), 100u);
	}
}

TEST_F(ClipWriterTest, UnwritableOrMissingFolderIsAnIoErrorNamingTheFile)
{
	fs::path locked = dir_ / "locked";
	fs::create_directories(locked);
	fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
	if (::access(locked.c_str(), W_OK) == 0) {
		// Root writes anywhere its permissions say no: sysfs takes no new
		// files from anyone.
		locked = "/sys";
		if (::access("/sys", F_OK) != 0 ||
		    std::system("touch /sys/.ts_probe 2>/dev/null") == 0)
			GTEST_SKIP() << "no folder here refuses new files to this user";
	}
	for (const char *name :
	     { "clip.mp4", "clip.mov", "clip.mkv", "f_%04d.exr", "f_%04d.png" }) {
		const fs::path out = locked / name;
		const auto format = clipFormatOf(out).value();
		if (!clipFormatAvailable(format))
			continue;
		auto writer = openClipWriter(out, specOf(kVideoSize, 25, 0));
		ASSERT_FALSE(writer) << out;
		EXPECT_EQ(writer.error().code, ErrorCode::IoError) << writer.error().message;
		const std::string named =
		        format == ClipFormat::ExrSequence || format == ClipFormat::PngSequence
		                ? sequenceFramePath(out, 1).value().string()
		                : out.string();
		EXPECT_NE(writer.error().message.find(named), std::string::npos)
		        << writer.error().message;
		auto missing =
		        openClipWriter(dir_ / "no_such_folder" / name, specOf(kVideoSize, 25, 0));
		ASSERT_FALSE(missing);
		EXPECT_EQ(missing.error().code, ErrorCode::IoError);
		EXPECT_NE(missing.error().message.find("no_such_folder"), std::string::npos);
	}
	fs::permissions(dir_ / "locked", fs::perms::owner_all);
	EXPECT_TRUE(fs::is_empty(dir_ / "locked"));
}

TEST_F(ClipWriterTest, FullDiskIsAnIoErrorAndLeavesNothing)
{
	// A file size limit stands in for a full disk: writes past it fail
	// (EFBIG) as they would with ENOSPC.
	rlimit old {};
	ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
	auto previous = std::signal(SIGXFSZ, SIG_IGN);
	rlimit limited = old;
	limited.rlim_cur = 96 * 1024;
	ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limited), 0);
	const cv::Size size(256, 192);
	cv::Mat noise(size, CV_32FC3);
	cv::RNG rng(5);
	std::vector<std::pair<std::string, core::Result<void>>> results;
	for (const char *name : { "full.mkv", "full.mov", "full_%04d.exr" }) {
		const fs::path out = dir_ / name;
		if (!clipFormatAvailable(clipFormatOf(out).value()))
			continue;
		core::Result<void> result;
		auto writer = openClipWriter(out, specOf(size, 25, 0));
		if (!writer) {
			results.emplace_back(name, std::unexpected(writer.error()));
			continue;
		}
		for (int i = 0; i < 40 && result; ++i) {
			rng.fill(noise, cv::RNG::UNIFORM, 0.0, 1.0);
			result = (*writer)->write(noise);
		}
		if (result)
			result = (*writer)->finish();
		results.emplace_back(name, result);
	}
	ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
	std::signal(SIGXFSZ, previous);
	for (const auto &[name, result] : results) {
		ASSERT_FALSE(result) << name << " was written past the file size limit";
		EXPECT_EQ(result.error().code, ErrorCode::IoError) << result.error().message;
		const std::string stem = fs::path(name).stem().string().substr(0, 4);
		EXPECT_NE(result.error().message.find(dir_.string() + "/" + stem),
		          std::string::npos)
		        << result.error().message;
	}
	EXPECT_TRUE(dirListing(dir_).empty());
}

TEST_F(ClipWriterTest, WriterDestroyedWithoutFinishLeavesNoFile)
{
	for (const char *name : { "c.mp4", "c.mov", "c.mkv", "c_%04d.exr", "c_%04d.dpx",
	                          "c_%04d.tif", "c_%04d.png" }) {
		const fs::path out = dir_ / name;
		if (!clipFormatAvailable(clipFormatOf(out).value()))
			continue;
		AudioClip audio;
		audio.channels = 1;
		audio.samples.assign(48000 * 4 / 25, 0.1f);
		const bool video = fs::path(name).extension() == ".mp4" ||
		                   fs::path(name).extension() == ".mov" ||
		                   fs::path(name).extension() == ".mkv";
		auto writer =
		        openClipWriter(out, specOf(kVideoSize, 25, 0), video ? &audio : nullptr);
		ASSERT_TRUE(writer) << writer.error().message;
		for (int i = 0; i < 3; ++i)
			ASSERT_TRUE((*writer)->write(movingPattern(kVideoSize, i)));
		EXPECT_FALSE(dirListing(dir_).empty()) << name << ": the temporaries are there";
		writer->reset(); // an error or Ctrl-C in the caller
		EXPECT_TRUE(dirListing(dir_).empty()) << name;
	}
}

TEST_F(ClipWriterTest, WrongFramesAreRefusedAndTheWriterGoesOn)
{
	for (const char *name : { "w.mkv", "w_%02d.exr" }) {
		const fs::path out = dir_ / name;
		if (!clipFormatAvailable(clipFormatOf(out).value()))
			continue;
		auto writer = openClipWriter(out, specOf(kImageSize, 25, 2));
		ASSERT_TRUE(writer) << writer.error().message;
		for (const cv::Mat &bad :
		     { movingPattern({ 66, 48 }, 0), cv::Mat(kImageSize, CV_8UC1, cv::Scalar(0)),
		       cv::Mat(kImageSize, CV_16UC3, cv::Scalar(0)), cv::Mat() }) {
			auto refused = (*writer)->write(bad);
			ASSERT_FALSE(refused);
			EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
			EXPECT_NE(refused.error().message.find(out.string()), std::string::npos);
		}
		ASSERT_TRUE((*writer)->write(movingPattern(kImageSize, 0)));
		auto mixed = (*writer)->write(movingPatternFloat(kImageSize, 1));
		ASSERT_FALSE(mixed);
		EXPECT_EQ(mixed.error().code, ErrorCode::InvalidArgument);
		ASSERT_TRUE((*writer)->write(movingPattern(kImageSize, 1)));
		auto extra = (*writer)->write(movingPattern(kImageSize, 2));
		ASSERT_FALSE(extra); // beyond ClipSpec::frames
		EXPECT_EQ(extra.error().code, ErrorCode::InvalidArgument);
		auto done = (*writer)->finish();
		EXPECT_TRUE(done) << done.error().message;
		EXPECT_FALSE((*writer)->finish());
	}
	if (clipFormatAvailable(ClipFormat::Mp4H264)) {
		auto odd = openClipWriter(dir_ / "odd.mp4", specOf({ 63, 48 }, 25, 0));
		ASSERT_FALSE(odd);
		EXPECT_EQ(odd.error().code, ErrorCode::InvalidArgument);
		EXPECT_NE(odd.error().message.find("even"), std::string::npos);
	}
	auto badSpec = openClipWriter(dir_ / "bad.mkv", specOf(kImageSize, 0.0, 0));
	ASSERT_FALSE(badSpec);
	EXPECT_EQ(badSpec.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(badSpec.error().message.find("fps"), std::string::npos);
}

TEST_F(ClipWriterTest, ShortOrEmptyClipIsRefusedAndLeavesNothing)
{
	for (const char *name : { "s.mkv", "s_%02d.png" }) {
		const fs::path out = dir_ / name;
		if (!clipFormatAvailable(clipFormatOf(out).value()))
			continue;
		auto writer = openClipWriter(out, specOf(kImageSize, 25, 3));
		ASSERT_TRUE(writer) << writer.error().message;
		ASSERT_TRUE((*writer)->write(movingPattern(kImageSize, 0)));
		auto done = (*writer)->finish();
		ASSERT_FALSE(done);
		EXPECT_EQ(done.error().code, ErrorCode::InvalidArgument);
		EXPECT_TRUE(dirListing(dir_).empty()) << name;
		auto empty = openClipWriter(out, specOf(kImageSize, 25, 0));
		ASSERT_TRUE(empty) << empty.error().message;
		EXPECT_FALSE((*empty)->finish());
		EXPECT_TRUE(dirListing(dir_).empty()) << name;
	}
}

TEST_F(ClipWriterTest, SidecarIsWrittenAtomicallyAndNotOverwritten)
{
	const std::string json = R"({"shot":"orbit","views":45})";
	ASSERT_TRUE(writeSidecar(dir_ / "clip.mp4", json));
	ASSERT_TRUE(writeSidecar(dir_ / "take_%04d.exr", "{}"));
	EXPECT_EQ(dirListing(dir_),
	          (std::vector<std::string> { "clip.mp4.json", "take.exr.json" }));
	auto text = [](const fs::path &path) {
		std::ifstream in(path);
		return std::string((std::istreambuf_iterator<char>(in)), {});
	};
	EXPECT_EQ(text(dir_ / "clip.mp4.json"), json);
	auto again = writeSidecar(dir_ / "clip.mp4", "{\"other\":1}");
	ASSERT_FALSE(again);
	EXPECT_EQ(again.error().code, ErrorCode::InvalidArgument);
	EXPECT_NE(again.error().message.find("clip.mp4.json"), std::string::npos);
	EXPECT_EQ(text(dir_ / "clip.mp4.json"), json);
	ASSERT_TRUE(writeSidecar(dir_ / "clip.mp4", "{\"other\":1}", true));
	EXPECT_EQ(text(dir_ / "clip.mp4.json"), "{\"other\":1}");
	EXPECT_EQ(dirListing(dir_).size(), 2u);
	auto missing = writeSidecar(dir_ / "nope" / "clip.mp4", json);
	ASSERT_FALSE(missing);
	EXPECT_EQ(missing.error().code, ErrorCode::IoError);
	EXPECT_FALSE(writeSidecar(dir_ / "clip.avi", json));
}
