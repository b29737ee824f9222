// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice import, run as a user would: clips cut here from OpenCV's
// vtest.avi by the ffmpeg CLI become a take whose frames equal ffmpeg's own
// decode and whose timestamps are ffprobe's; still images (the temple ring
// and a set written here) become one-frame cameras placed by their angles;
// bad input fails naming the file and leaves no take behind.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_support.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using timeslice::core::JournalRecord;
using timeslice::core::TakeReader;

namespace {

using timeslice::test::ShellRun;

ShellRun runTimeslice(const std::string &args)
{
	return timeslice::test::runShell(timeslice::test::builtProgram().string() + " " + args);
}

/// \p p in single quotes for the shell.
std::string quoted(const fs::path &p)
{
	std::string q(1, '\'');
	q.append(p.string());
	q.push_back('\'');
	return q;
}

std::vector<char> readBytes(const fs::path &file)
{
	std::ifstream in(file, std::ios::binary);
	return { std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>() };
}

bool haveFfmpeg()
{
	return std::system("ffmpeg -version >/dev/null 2>&1") == 0 &&
	       std::system("ffprobe -version >/dev/null 2>&1") == 0;
}

/// Nanoseconds of \p pts (>= 0) in time base num/den, rounded as
/// av_rescale_q does (to nearest, halves up), without overflow.
std::int64_t ptsToNs(std::int64_t pts, std::int64_t num, std::int64_t den)
{
	EXPECT_GE(pts, 0);
	const std::int64_t perUnit = num * 1'000'000'000;
	return pts / den * perUnit + (pts % den * perUnit + den / 2) / den;
}

class Import : public timeslice::test::ScratchDirTest
{
protected:
	fs::path path(const std::string &name) const { return dir_ / name; }

	/// Runs ffmpeg with \p args (quiet); true on success.
	static bool ffmpeg(const std::string &args)
	{
		return std::system(("ffmpeg -v error -y " + args + " </dev/null").c_str()) == 0;
	}

	/// A short 10 fps test clip of \p size (lavfi testsrc), no sound.
	fs::path testClip(const std::string &name, const std::string &size, int frames = 3)
	{
		const fs::path clip = path(name);
		EXPECT_TRUE(ffmpeg("-f lavfi -i testsrc=size=" + size + ":rate=10 -frames:v " +
		                   std::to_string(frames) + " -c:v ffv1 " + quoted(clip)));
		return clip;
	}

	/// Every frame of \p clip as ffmpeg decodes it (BGR, converted with
	/// swscale's bilinear flags as the file backend converts).
	std::vector<cv::Mat> referenceFrames(const fs::path &clip, int width, int height)
	{
		const fs::path raw = path(clip.filename().string() + ".bgr");
		EXPECT_TRUE(ffmpeg("-i " + quoted(clip) +
		                   " -map 0:v:0 -fps_mode passthrough -sws_flags bilinear -f "
		                   "rawvideo -pix_fmt bgr24 " +
		                   quoted(raw)));
		const std::vector<char> bytes = readBytes(raw);
		const std::size_t frameSize = static_cast<std::size_t>(width) * height * 3;
		EXPECT_EQ(bytes.size() % frameSize, 0u);
		std::vector<cv::Mat> frames;
		for (std::size_t at = 0; at + frameSize <= bytes.size(); at += frameSize) {
			cv::Mat f(height, width, CV_8UC3);
			std::memcpy(f.data, bytes.data() + at, frameSize);
			frames.push_back(f);
		}
		return frames;
	}

	/// The time base of \p clip's stream \p stream ("v:0", "a:0"), from ffprobe.
	static std::pair<std::int64_t, std::int64_t> timeBase(const fs::path &clip,
	                                                      const std::string &stream)
	{
		const std::string tb =
		        timeslice::test::runShell("ffprobe -v error -select_streams " + stream +
		                                          " -show_entries "
		                                          "stream=time_base -of "
		                                          "csv=p=0 " +
		                                          quoted(clip),
		                                  true)
		                .output;
		std::int64_t num = 0, den = 0;
		char slash = 0;
		std::istringstream(tb) >> num >> slash >> den;
		EXPECT_GT(num, 0) << tb;
		EXPECT_GT(den, 0) << tb;
		return { num, den };
	}

	/// The start of \p clip's stream \p stream, in ns, from ffprobe.
	static std::int64_t streamStartNs(const fs::path &clip, const std::string &stream)
	{
		const auto [num, den] = timeBase(clip, stream);
		const std::string start =
		        timeslice::test::runShell("ffprobe -v error -select_streams " + stream +
		                                          " -show_entries stream=start_pts -of "
		                                          "csv=p=0 " +
		                                          quoted(clip),
		                                  true)
		                .output;
		std::int64_t pts = -1;
		std::istringstream(start) >> pts;
		return ptsToNs(pts, num, den);
	}

	/// The presentation times of \p clip's video frames, in ns, from ffprobe.
	std::vector<std::int64_t> frameTimesNs(const fs::path &clip)
	{
		const auto [num, den] = timeBase(clip, "v:0");
		const std::string pts =
		        timeslice::test::runShell("ffprobe -v error -select_streams v:0 "
		                                  "-show_entries frame=best_effort_timestamp -of "
		                                  "csv=p=0 " +
		                                          quoted(clip),
		                                  true)
		                .output;
		// One "pts," line per frame, blank lines between (side data).
		std::vector<std::int64_t> ns;
		std::istringstream lines(pts);
		for (std::string line; std::getline(lines, line);) {
			std::istringstream field(line);
			if (std::int64_t v = 0; field >> v)
				ns.push_back(ptsToNs(v, num, den));
		}
		return ns;
	}

	/// Neither the take folder \p take nor any partial one is in the scratch folder.
	void expectNoTake(const std::string &take)
	{
		EXPECT_FALSE(fs::exists(path(take))) << take << " was left behind";
		for (const auto &name : listing())
			EXPECT_EQ(name.find(".partial-"), std::string::npos)
			        << name << " was left behind";
	}

	/// A failing run: exit code 1, the message names \p culprit.
	void expectFailure(const std::string &args, const std::string &culprit)
	{
		const ShellRun run = runTimeslice(args);
		EXPECT_EQ(run.exitCode, 1) << run.output;
		EXPECT_NE(run.output.find(culprit), std::string::npos)
		        << "the message does not name " << culprit << ":\n"
		        << run.output;
	}

	/// Five views view03..view07.png (40x30; view05 grey), view09 after a gap.
	void writeViews()
	{
		fs::create_directories(path("views"));
		for (int n : { 3, 4, 5, 6, 7, 9 }) {
			cv::Mat image = timeslice::test::texturedImage(cv::Size(40, 30),
			                                               static_cast<unsigned>(n));
			if (n == 5)
				cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
			char name[32];
			std::snprintf(name, sizeof(name), "view%02d.png", n);
			ASSERT_TRUE(cv::imwrite((path("views") / name).string(), image));
		}
	}
};

/// Checks a take's camera \p index against a clip: every frame, timestamps, rate.
void expectCameraIsClip(const TakeReader &take, std::size_t index,
                        const std::vector<cv::Mat> &reference,
                        const std::vector<std::int64_t> &timesNs, const std::string &clip)
{
	SCOPED_TRACE(clip);
	const auto &cam = take.manifest().cameras[index];
	const std::vector<JournalRecord> frames = take.frames(index);
	ASSERT_FALSE(reference.empty());
	ASSERT_EQ(frames.size(), reference.size());
	ASSERT_EQ(timesNs.size(), reference.size());
	EXPECT_EQ(cam.frames, reference.size());
	EXPECT_EQ(cam.dropped, 0u);
	EXPECT_EQ(take.journal(index).size(), frames.size()) << "only frames are journalled";
	EXPECT_NEAR(cam.rate, 10.0, 1e-9);
	for (std::size_t i = 0; i < frames.size(); ++i) {
		EXPECT_EQ(frames[i].sequence, i);
		EXPECT_EQ(frames[i].deviceNs, timesNs[i]) << "frame " << i;
		EXPECT_EQ(frames[i].hostNs, frames[i].deviceNs) << "frame " << i;
		if (i > 0) {
			EXPECT_NEAR(
			        static_cast<double>(frames[i].deviceNs - frames[i - 1].deviceNs),
			        1e8, 1e6)
			        << "frame " << i << " is not 1/10 s after the one before";
		}
		auto mat = take.readFrameMat(index, frames[i]);
		ASSERT_TRUE(mat) << mat.error().message;
		EXPECT_EQ(cv::norm(*mat, reference[i], cv::NORM_INF), 0.0) << "frame " << i;
	}
}

} // namespace

TEST_F(Import, HelpTeachesBothForms)
{
	const ShellRun run = runTimeslice("import --help");
	EXPECT_EQ(run.exitCode, 0) << run.output;
	for (const char *text :
	     { "--stills", "--angles", "--out", "--ids", "--positions", "--angles-deg", "--codec",
	       "timeslice import left.mp4", "templeR%04d.png" })
		EXPECT_NE(run.output.find(text), std::string::npos) << text << "\n" << run.output;
}

TEST_F(Import, ClipsBecomeATakeFrameForFrame)
{
	const fs::path samples = timeslice::test::opencvSamples();
	if (samples.empty() || !fs::exists(samples / "vtest.avi"))
		GTEST_SKIP() << "Debian's opencv-doc sample data (vtest.avi) is not installed";
	if (!haveFfmpeg())
		GTEST_SKIP() << "the ffmpeg command-line tools are not installed";
	const fs::path sound = "/usr/share/sounds/freedesktop/stereo/bell.oga";
	if (!fs::exists(sound))
		GTEST_SKIP() << sound << " (sound-theme-freedesktop) is not installed";
	const bool x264 = std::system("ffmpeg -hide_banner -encoders 2>/dev/null | grep -q "
	                              "libx264") == 0;
	const std::string vtest = quoted(samples / "vtest.avi");
	// Three cameras cut at different frames of one video: H.264 (B-frames)
	// in MP4; MPEG-2 with AC-3 sound (a bell, looped) in MPEG-TS, whose
	// clock starts at 1.4 s, like a camcorder's .mts; MPEG-4 part 2 in
	// Matroska.
	const fs::path left = path("left.mp4"), centre = path("centre.ts"),
	               right = path("right.mkv");
	ASSERT_TRUE(ffmpeg("-i " + vtest +
	                   " -vf trim=start_frame=0:end_frame=30,scale=192:144 -an " +
	                   (x264 ? "-c:v libx264 -preset veryfast" : "-c:v mpeg4 -q:v 3") +
	                   " -pix_fmt yuv420p " + quoted(left)));
	ASSERT_TRUE(ffmpeg("-i " + vtest + " -stream_loop 14 -i " + quoted(sound) +
	                   " -map 0:v -map 1:a -vf trim=start_frame=40:end_frame=65,scale=192:144 "
	                   "-c:v mpeg2video -q:v 3 -c:a ac3 " +
	                   quoted(centre)));
	ASSERT_TRUE(ffmpeg("-i " + vtest +
	                   " -vf trim=start_frame=80:end_frame=100,scale=192:144 -an -c:v mpeg4 "
	                   "-q:v 3 " +
	                   quoted(right)));

	const fs::path takeDir = path("take");
	const ShellRun run =
	        runTimeslice("import " + quoted(left) + " " + quoted(centre) + " " + quoted(right) +
	                     " --out " + quoted(takeDir) + " --positions 0,1.5,3");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	EXPECT_NE(run.output.find("import: left: 30 frames"), std::string::npos) << run.output;
	EXPECT_NE(run.output.find("import: centre: 25 frames from " + centre.string() +
	                          ", sound kept"),
	          std::string::npos)
	        << run.output;

	auto take = TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	EXPECT_TRUE(take->repairNote().empty()) << take->repairNote();
	const auto &m = take->manifest();
	EXPECT_TRUE(m.complete);
	EXPECT_EQ(m.name, "take");
	EXPECT_EQ(m.storage, "raw");
	ASSERT_EQ(m.cameras.size(), 3u);
	const std::vector<fs::path> clips = { left, centre, right };
	const std::vector<std::string> ids = { "left", "centre", "right" };
	const std::vector<double> positions = { 0, 1.5, 3 };
	for (std::size_t i = 0; i < clips.size(); ++i) {
		const auto &c = m.cameras[i];
		EXPECT_EQ(c.id, ids[i]);
		EXPECT_EQ(c.backend, "import");
		EXPECT_EQ(c.device, clips[i].string());
		EXPECT_EQ(c.width, 192);
		EXPECT_EQ(c.height, 144);
		EXPECT_EQ(c.format, timeslice::core::PixelFormat::Bgr8);
		EXPECT_EQ(c.position, positions[i]);
		EXPECT_TRUE(c.positionGiven);
		EXPECT_NE(m.rigSnapshot.find("id: \"" + ids[i] + "\""), std::string::npos)
		        << m.rigSnapshot;
		expectCameraIsClip(*take, i, referenceFrames(clips[i], 192, 144),
		                   frameTimesNs(clips[i]), clips[i].string());
	}
	// The MPEG-TS clock does not start at zero, and the take keeps it.
	EXPECT_GT(take->frames(1).front().deviceNs, 1'000'000'000);
	EXPECT_EQ(m.startHostNs,
	          std::min({ take->frames(0).front().hostNs, take->frames(1).front().hostNs,
	                     take->frames(2).front().hostNs }));

	// The sound of the clip that has one, as ffmpeg decodes it (32-bit float).
	EXPECT_FALSE(fs::exists(takeDir / "left" / "audio.wav"));
	EXPECT_FALSE(fs::exists(takeDir / "right" / "audio.wav"));
	const std::vector<char> wav = readBytes(takeDir / "centre" / "audio.wav");
	ASSERT_GT(wav.size(), 44u);
	EXPECT_EQ(std::string(wav.data(), 4), "RIFF");
	EXPECT_EQ(std::string(wav.data() + 8, 8), "WAVEfmt ");
	std::uint16_t formatTag = 0, channels = 0;
	std::uint32_t rate = 0, dataBytes = 0;
	std::memcpy(&formatTag, wav.data() + 20, 2);
	std::memcpy(&channels, wav.data() + 22, 2);
	std::memcpy(&rate, wav.data() + 24, 4);
	std::memcpy(&dataBytes, wav.data() + 40, 4);
	EXPECT_EQ(formatTag, 3); // IEEE float
	EXPECT_EQ(channels, 2);
	EXPECT_EQ(rate, 44100u);
	ASSERT_EQ(dataBytes, wav.size() - 44);
	// 15 bells of 0.139 s.
	EXPECT_NEAR(dataBytes / 8.0 / 44100.0, 15 * 0.139478, 0.05);
	ASSERT_TRUE(ffmpeg("-i " + quoted(centre) + " -map 0:a:0 -c:a pcm_f32le -f f32le " +
	                   quoted(path("centre.f32"))));
	const std::vector<char> sound32 = readBytes(path("centre.f32"));
	ASSERT_EQ(sound32.size(), dataBytes);
	EXPECT_TRUE(std::equal(sound32.begin(), sound32.end(), wav.begin() + 44));
	// Where the WAV starts on the frames' clock (the MPEG-TS audio stream's
	// start, not the video's) is in the manifest, for alignment to find.
	const std::int64_t audioStart = streamStartNs(centre, "a:0");
	EXPECT_GT(audioStart, 1'000'000'000);
	EXPECT_NE(audioStart, take->frames(1).front().deviceNs);
	EXPECT_EQ(m.cameras[1].audioStartNs, audioStart);
	EXPECT_EQ(m.cameras[0].audioStartNs, 0);
	EXPECT_EQ(m.cameras[2].audioStartNs, 0);

	// take info reads it.
	const ShellRun info = runTimeslice("take info " + quoted(takeDir));
	EXPECT_EQ(info.exitCode, 0) << info.output;
	const std::vector<int> counts = { 30, 25, 20 };
	for (std::size_t i = 0; i < ids.size(); ++i) {
		const std::size_t line = info.output.find("  " + ids[i] + " ");
		ASSERT_NE(line, std::string::npos) << info.output;
		EXPECT_EQ(info.output.find("import 192x144 bgr8 @ 10 fps: " +
		                                   std::to_string(counts[i]) + " frames, 0 dropped",
		                           line),
		          info.output.find_first_not_of(' ', line + 2 + ids[i].size()))
		        << info.output;
	}
	expectNoTake("take.partial");
}

TEST_F(Import, SameStemsAnglesFfv1AndMaxFrames)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "the ffmpeg command-line tools are not installed";
	fs::create_directories(path("a"));
	fs::create_directories(path("b"));
	const fs::path a = testClip("a/clip one.mkv", "64x48", 5);
	const fs::path b = testClip("b/clip one.mkv", "64x48", 5);
	const fs::path takeDir = path("takes/arc");
	const ShellRun run =
	        runTimeslice("import " + quoted(a) + " " + quoted(b) + " --out " + quoted(takeDir) +
	                     " --angles-deg=-20,20 --codec ffv1 --max-frames 2 "
	                     "--format mono8");
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto take = TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	const auto &m = take->manifest();
	EXPECT_EQ(m.storage, "ffv1");
	ASSERT_EQ(m.cameras.size(), 2u);
	EXPECT_EQ(m.cameras[0].id, "clip_one");
	EXPECT_EQ(m.cameras[1].id, "clip_one-2");
	EXPECT_EQ(m.cameras[0].position, -20.0);
	EXPECT_EQ(m.cameras[1].position, 20.0);
	EXPECT_TRUE(m.cameras[0].positionGiven);
	EXPECT_NE(m.rigSnapshot.find("angle_deg: -20"), std::string::npos) << m.rigSnapshot;
	const std::vector<cv::Mat> reference = referenceFrames(a, 64, 48);
	ASSERT_EQ(reference.size(), 5u);
	for (std::size_t i = 0; i < 2; ++i) {
		EXPECT_EQ(m.cameras[i].format, timeslice::core::PixelFormat::Mono8);
		const auto frames = take->frames(i);
		ASSERT_EQ(frames.size(), 2u) << "--max-frames 2";
		auto mat = take->readFrameMat(i, frames[1]);
		ASSERT_TRUE(mat) << mat.error().message;
		cv::Mat grey;
		cv::cvtColor(reference[1], grey, cv::COLOR_BGR2GRAY);
		// swscale's grey and OpenCV's differ in rounding only.
		EXPECT_LE(cv::norm(*mat, grey, cv::NORM_INF), 2.0);
	}
}

TEST_F(Import, TempleRingStillsPlacedByTheirAngles)
{
	const fs::path data = timeslice::test::dataDir();
	if (data.empty() || !fs::exists(data / "templering" / "templeR_ang.txt"))
		GTEST_SKIP() << "TIMESLICE_DATA with templering/ is not available";
	const fs::path ring = data / "templering";
	const fs::path takeDir = path("temple");
	const ShellRun run =
	        runTimeslice("import --stills " + quoted(ring / "templeR%04d.png") + " --angles " +
	                     quoted(ring / "templeR_ang.txt") + " --out " + quoted(takeDir));
	ASSERT_EQ(run.exitCode, 0) << run.output;
	std::map<std::string, std::pair<double, double>> angles; // image: lat, lon
	std::ifstream in(ring / "templeR_ang.txt");
	double lat = 0, lon = 0;
	for (std::string image; in >> lat >> lon >> image;)
		angles[image] = { lat, lon };
	ASSERT_EQ(angles.size(), 47u);

	auto take = TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	const auto &m = take->manifest();
	ASSERT_EQ(m.cameras.size(), 47u);
	for (std::size_t i = 0; i < m.cameras.size(); ++i) {
		const auto &c = m.cameras[i];
		char name[32];
		std::snprintf(name, sizeof(name), "templeR%04zu.png", i + 1);
		SCOPED_TRACE(name);
		EXPECT_EQ(c.id, fs::path(name).stem().string());
		EXPECT_EQ(fs::path(c.device).filename().string(), name);
		EXPECT_EQ(c.width, 480);
		EXPECT_EQ(c.height, 640);
		EXPECT_EQ(c.position, angles.at(name).second) << "the longitude";
		const auto frames = take->frames(i);
		ASSERT_EQ(frames.size(), 1u);
		EXPECT_EQ(frames[0].deviceNs, 0);
		EXPECT_EQ(frames[0].hostNs, 0);
		auto mat = take->readFrameMat(i, frames[0]);
		ASSERT_TRUE(mat) << mat.error().message;
		const cv::Mat png = cv::imread((ring / name).string(), cv::IMREAD_COLOR);
		EXPECT_EQ(cv::norm(*mat, png, cv::NORM_INF), 0.0);
	}
	// The latitude is kept in the rig snapshot.
	EXPECT_NE(m.rigSnapshot.find("latitude_deg: \"-82.173913\""), std::string::npos)
	        << m.rigSnapshot.substr(0, 600);
	EXPECT_EQ(runTimeslice("take info " + quoted(takeDir)).exitCode, 0);
}

TEST_F(Import, SyntheticStillsWithAPlainAnglesFile)
{
	writeViews();
	{
		std::ofstream angles(path("angles.txt"));
		angles << "# image angle_deg\nview03.png -30\nview04.png -12.5\nview05.png 0\n"
		          "view06.png 12.5\nview07.png 30\nview09.png 90\n";
	}
	const fs::path takeDir = path("views-take");
	const ShellRun run = runTimeslice("import --stills " + quoted(path("views/view%02d.png")) +
	                                  " --angles " + quoted(path("angles.txt")) + " --out " +
	                                  quoted(takeDir));
	ASSERT_EQ(run.exitCode, 0) << run.output;
	auto take = TakeReader::open(takeDir);
	ASSERT_TRUE(take) << take.error().message;
	const auto &m = take->manifest();
	// From the lowest number up to the gap at 8.
	ASSERT_EQ(m.cameras.size(), 5u);
	const std::vector<double> expected = { -30, -12.5, 0, 12.5, 30 };
	for (std::size_t i = 0; i < 5; ++i) {
		char name[32];
		std::snprintf(name, sizeof(name), "view%02zu.png", i + 3);
		SCOPED_TRACE(name);
		EXPECT_EQ(m.cameras[i].id, fs::path(name).stem().string());
		EXPECT_EQ(m.cameras[i].position, expected[i]);
		EXPECT_TRUE(m.cameras[i].positionGiven);
		EXPECT_EQ(m.cameras[i].format, timeslice::core::PixelFormat::Bgr8);
		const auto frames = take->frames(i);
		ASSERT_EQ(frames.size(), 1u);
		auto mat = take->readFrameMat(i, frames[0]);
		ASSERT_TRUE(mat) << mat.error().message;
		// The grey view too, as BGR.
		const cv::Mat png =
		        cv::imread(path("views").string() + "/" + name, cv::IMREAD_COLOR);
		EXPECT_EQ(cv::norm(*mat, png, cv::NORM_INF), 0.0);
	}

	// --first, no angles: positions are the index.
	const ShellRun second =
	        runTimeslice("import --stills " + quoted(path("views/view%02d.png")) +
	                     " --first 5 --codec ffv1 --out " + quoted(path("from5")));
	ASSERT_EQ(second.exitCode, 0) << second.output;
	auto from5 = TakeReader::open(path("from5"));
	ASSERT_TRUE(from5) << from5.error().message;
	ASSERT_EQ(from5->manifest().cameras.size(), 3u);
	// A rig file camera without a position sits at its index.
	EXPECT_EQ(from5->manifest().rigSnapshot.find("position"), std::string::npos)
	        << from5->manifest().rigSnapshot;
	for (std::size_t i = 0; i < 3; ++i) {
		EXPECT_EQ(from5->manifest().cameras[i].position, static_cast<double>(i));
		EXPECT_FALSE(from5->manifest().cameras[i].positionGiven) << "only its index";
		auto mat = from5->readFrameMat(i, from5->frames(i).at(0));
		ASSERT_TRUE(mat) << mat.error().message;
		char name[32];
		std::snprintf(name, sizeof(name), "view%02zu.png", i + 5);
		EXPECT_EQ(cv::norm(*mat, cv::imread(path("views").string() + "/" + name),
		                   cv::NORM_INF),
		          0.0)
		        << name;
	}
}

TEST_F(Import, BadVideoInputLeavesNoTake)
{
	if (!haveFfmpeg())
		GTEST_SKIP() << "the ffmpeg command-line tools are not installed";
	const fs::path a = testClip("a.mkv", "192x144");
	const fs::path small = testClip("small.mkv", "160x120");
	expectFailure("import " + quoted(a) + " " + quoted(small) + " --out " +
	                      quoted(path("take")),
	              small.string() + " is 160x120, but " + a.string() + " is 192x144");
	expectNoTake("take");

	expectFailure("import " + quoted(a) + " " + quoted(path("nosuch.mkv")) + " --out " +
	                      quoted(path("take")),
	              path("nosuch.mkv").string() + ": no such file");
	expectNoTake("take");

	{
		std::ofstream junk(path("junk.mp4"));
		junk << "this is not a video, only a few words of text\n";
	}
	expectFailure("import " + quoted(a) + " " + quoted(path("junk.mp4")) + " --out " +
	                      quoted(path("take")),
	              path("junk.mp4").string() + ": cannot be read as a video file");
	expectNoTake("take");

	const fs::path bell = "/usr/share/sounds/freedesktop/stereo/bell.oga";
	if (fs::exists(bell)) {
		expectFailure("import " + quoted(a) + " " + quoted(bell) + " --out " +
		                      quoted(path("take")),
		              bell.string() + ": no video stream");
		expectNoTake("take");
	}

	expectFailure("import " + quoted(a) + " --ids a,b --out " + quoted(path("take")),
	              "--ids names 2 cameras for 1 files");
	expectFailure("import " + quoted(a) + " --ids 'no/slash' --out " + quoted(path("take")),
	              "camera id 'no/slash'");
	expectNoTake("take");

	// An existing take is never touched.
	fs::create_directories(path("take"));
	{
		std::ofstream marker(path("take") / "keep.txt");
		marker << "keep";
	}
	expectFailure("import " + quoted(a) + " --out " + quoted(path("take")),
	              path("take").string() + ": exists already");
	EXPECT_EQ(fs::directory_iterator(path("take"))->path().filename(), "keep.txt");
	EXPECT_EQ(std::distance(fs::directory_iterator(path("take")), fs::directory_iterator()), 1);
}

TEST_F(Import, BadStillsLeaveNoTake)
{
	writeViews();
	const std::string pattern = quoted(path("views/view%02d.png"));
	{
		std::ofstream angles(path("angles.txt"));
		angles << "view03.png 0\nview04.png 10\nview06.png 30\nview07.png 40\n";
	}
	expectFailure("import --stills " + pattern + " --angles " + quoted(path("angles.txt")) +
	                      " --out " + quoted(path("take")),
	              "lists no angle for " + (path("views") / "view05.png").string());
	expectNoTake("take");

	{
		std::ofstream angles(path("bad-angles.txt"));
		angles << "view03.png 0\nview04.png ten\n";
	}
	expectFailure("import --stills " + pattern + " --angles " + quoted(path("bad-angles.txt")) +
	                      " --out " + quoted(path("take")),
	              path("bad-angles.txt").string() + ":2:");
	expectNoTake("take");

	cv::imwrite(path("views/view06.png").string(),
	            timeslice::test::texturedImage(cv::Size(32, 30), 6));
	expectFailure("import --stills " + pattern + " --out " + quoted(path("take")),
	              (path("views") / "view06.png").string() + " is 32x30, but " +
	                      (path("views") / "view03.png").string() + " is 40x30");
	expectNoTake("take");

	expectFailure("import --stills " + quoted(path("views/shot%03d.jpg")) + " --out " +
	                      quoted(path("take")),
	              "views/shot%03d.jpg': no file in");
	expectFailure("import --stills " + quoted(path("views/view.png")) + " --out " +
	                      quoted(path("take")),
	              "no number conversion");
	expectFailure("import --stills " + pattern + " --first 8 --out " + quoted(path("take")),
	              (path("views") / "view08.png").string());
	expectNoTake("take");
}
