// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The virtual scene textured with photographs: the background is the first
// photo unscaled and centred (checked against the photo resampled through
// the plane's homography, written out here independently), each panel the
// next photo cropped to its shape, the same options give the same bytes,
// the scene cache tells photos apart by content, a file that cannot be
// loaded is named with its camera, and scenes without photos are the bytes
// they were before photos existed.
#include "timeslice/capture/virtual_scene.h"

#include <cmath>
#include <filesystem>
#include <optional>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture_test_support.h"
#include "test_support.h"
#include "timeslice/capture/rig.h"

using namespace timeslice::capture;
using timeslice::core::ErrorCode;
namespace fs = std::filesystem;

namespace {

std::uint64_t fnv1a(const std::uint8_t *data, std::size_t size)
{
	std::uint64_t h = 1469598103934665603ull;
	for (std::size_t i = 0; i < size; ++i)
		h = (h ^ data[i]) * 1099511628211ull;
	return h;
}

std::uint64_t fnv1a(const cv::Mat &bgr)
{
	return fnv1a(bgr.data, bgr.total() * bgr.elemSize());
}

/// Photo \p name of Debian's opencv-doc package (from openCvDocTextures()).
std::string docPhoto(const std::string &name)
{
	for (const auto &path : openCvDocTextures())
		if (fs::path(path).filename() == name)
			return path;
	return {};
}

bool haveOpenCvDoc()
{
	for (const auto &path : openCvDocTextures())
		if (!fs::is_regular_file(path))
			return false;
	return true;
}

/// Skips the test where Debian's opencv-doc photos are not installed.
#define SKIP_WITHOUT_OPENCV_DOC()                                                                  \
	do {                                                                                       \
		if (!haveOpenCvDoc())                                                              \
			GTEST_SKIP() << "Debian's opencv-doc photos are not installed ("           \
			             << openCvDocTextures()[0] << ")";                             \
	} while (false)

VirtualSceneOptions photoOptions(std::uint64_t seed, int objects, std::vector<std::string> files)
{
	VirtualSceneOptions options { seed, objects, {} };
	options.textureFiles = std::move(files);
	return options;
}

/// Camera 0 of an arc (at the origin, looking along +z), \p size pixels.
VirtualView frontView(cv::Size size)
{
	VirtualView view;
	view.size = size;
	return view;
}

/// Normalised cross-correlation of two images of one size (all channels).
double correlation(const cv::Mat &a, const cv::Mat &b)
{
	cv::Mat fa, fb;
	a.reshape(1).convertTo(fa, CV_64F);
	b.reshape(1).convertTo(fb, CV_64F);
	fa -= cv::mean(fa)[0];
	fb -= cv::mean(fb)[0];
	return fa.dot(fb) / std::sqrt(fa.dot(fa) * fb.dot(fb));
}

/// The region where \p a and \p b differ.
cv::Rect differingBox(const cv::Mat &a, const cv::Mat &b)
{
	cv::Mat diff, grey;
	cv::absdiff(a, b, diff);
	cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
	return cv::boundingRect(grey > 0);
}

} // namespace

TEST(VirtualPhoto, ScenesWithoutPhotosAreTheBytesTheyWereBefore)
{
	// FNV-1a 64 checksums of these frames as the code before photo textures
	// existed rendered them (commit 4710cb7: this test's frames and
	// checksum, printed by a build of that commit, Release, Debian 12's
	// OpenCV 4.6; the RelWithDebInfo+ASan build gives the same). Procedural
	// scenes, their cache, flashes and Bayer sampling must not have moved a
	// byte, and a photo scene built first must not change them either. An
	// OpenCV that rounds its warps differently needs them printed afresh
	// from that commit.
	std::optional<VirtualScene> photos;
	if (haveOpenCvDoc())
		photos.emplace(photoOptions(7, 4, openCvDocTextures()));
	const VirtualScene scene(VirtualSceneOptions {});
	VirtualView view = frontView(cv::Size(320, 180));
	view.position = 2;
	EXPECT_EQ(fnv1a(scene.renderBgr(view, 1.3)), 0xedaa0077b4162e99ull);
	const VirtualScene empty(VirtualSceneOptions { 5, 0, {} });
	EXPECT_EQ(fnv1a(empty.renderBgr(view, 0.0)), 0xfc99caa12b643a22ull);

	CameraConfig c;
	c.id = "cam3";
	c.backend = "virtual";
	c.format = PixelFormat::BayerRggb8;
	c.width = 160;
	c.height = 120;
	c.rate = 25;
	c.position = 3;
	c.options = { { "seed", "11" },
		      { "objects", "4" },
		      { "step_deg", "4" },
		      { "flash", "400" },
		      { "start_offset_ms", "35.6" },
		      { "paced", "false" } };
	const std::pair<std::uint64_t, std::uint64_t> frames[] = {
		{ 0, 0x19bf719194a6e7f3ull }, // unlit
		{ 10, 0x4d5d771e547d5365ull }, // inside the flash
	};
	for (const auto &[sequence, checksum] : frames) {
		auto bytes = virtualFrameBytes(c, sequence);
		ASSERT_TRUE(bytes) << bytes.error().message;
		EXPECT_EQ(fnv1a(bytes->data(), bytes->size()), checksum) << "frame " << sequence;
	}
}

TEST(VirtualPhoto, TheBackgroundIsTheFirstPhotoUnscaledCentredAndMirroredBeyond)
{
	SKIP_WITHOUT_OPENCV_DOC();
	const std::string file = docPhoto("building.jpg");
	const cv::Mat photo = cv::imread(file, cv::IMREAD_COLOR);
	ASSERT_FALSE(photo.empty());
	ASSERT_LT(photo.cols, 2048); // smaller than the texture: used as it is
	const VirtualScene scene(photoOptions(3, 0, { file }));

	// The background plane: 28 x 16 m at z = 10 m, 2048 x 1170 texels, so
	// texel (u, v) lies at x = -14 + u * 28 / 2048, y = -8 + v * 16 / 1170;
	// the photo's pixel (0, 0) is texel ((2048 - cols) / 2, (1170 - rows) / 2).
	// A camera at (cx, 0, 0) looking along +z with focal length f = width
	// sees x = cx + (px - width / 2) * 10 / f.
	const cv::Size size(640, 360);
	auto expected = [&](double cameraX, int shiftX) {
		cv::Mat mapX(size, CV_32F), mapY(size, CV_32F);
		const int offsetX = (2048 - photo.cols) / 2, offsetY = (1170 - photo.rows) / 2;
		for (int y = 0; y < size.height; ++y)
			for (int x = 0; x < size.width; ++x) {
				const double wx =
				        cameraX + (x - size.width / 2.0) * 10 / size.width;
				const double wy = (y - size.height / 2.0) * 10 / size.width;
				double u = (wx + 14) * 2048 / 28 - offsetX + shiftX;
				const double v = (wy + 8) * 1170 / 16 - offsetY;
				// Beyond the photo's last column the plane shows its mirror image.
				if (u > photo.cols - 1)
					u = 2.0 * (photo.cols - 1) - u;
				mapX.at<float>(y, x) = static_cast<float>(u);
				mapY.at<float>(y, x) = static_cast<float>(v);
			}
		cv::Mat out;
		cv::remap(photo, out, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
		return out;
	};
	auto meanAbsDiff = [](const cv::Mat &a, const cv::Mat &b) {
		cv::Mat diff;
		cv::absdiff(a, b, diff);
		const cv::Scalar m = cv::mean(diff);
		return (m[0] + m[1] + m[2]) / 3;
	};

	// Straight ahead: the photo itself, at 73 texels per metre against the
	// view's 64 pixels (no coarser level), to rounding.
	const cv::Mat front = scene.renderBgr(frontView(size), 0.0);
	EXPECT_LT(meanAbsDiff(front, expected(0, 0)), 0.25);
	// One photo pixel off is far worse: the test sees the placement.
	EXPECT_GT(meanAbsDiff(front, expected(0, 1)), 4 * meanAbsDiff(front, expected(0, 0)));
	EXPECT_GT(correlation(front, expected(0, 0)), 0.99);

	// From x = 8 m, seeing x = 3..13 m: the photo ends at x = 5.9 m and
	// continues mirrored, without the sky showing.
	VirtualView right = frontView(size);
	right.layout = RigLayout::Line;
	right.spacingM = 1;
	right.position = 8;
	const cv::Mat beyond = scene.renderBgr(right, 0.0);
	EXPECT_LT(meanAbsDiff(beyond, expected(8, 0)), 0.25);
	EXPECT_GT(correlation(beyond, expected(8, 0)), 0.99);
}

TEST(VirtualPhoto, EachPanelShowsTheNextPhotoCroppedToItsShapeInABrightFrame)
{
	SKIP_WITHOUT_OPENCV_DOC();
	const std::vector<std::string> files = { docPhoto("building.jpg"), docPhoto("baboon.jpg") };
	// Seed 7's panel is 1.9 times as wide as it is high.
	const VirtualScene scene(photoOptions(7, 1, files));
	const VirtualScene background(photoOptions(7, 0, files));
	// The motion is the procedural scene's, photos or not.
	const VirtualScene procedural(VirtualSceneOptions { 7, 1, {} });
	for (double t = 0; t < 5; t += 0.5)
		EXPECT_EQ(scene.objectCentre(0, t), procedural.objectCentre(0, t));

	// A time when the panel is wholly in view.
	const cv::Size size(640, 360);
	const VirtualView view = frontView(size);
	const cv::Mat back = background.renderBgr(view, 0.0);
	double t = 0;
	cv::Mat frame;
	cv::Rect box;
	for (; t < 6; t += 0.05) {
		frame = scene.renderBgr(view, t);
		box = differingBox(frame, back);
		if (box.x > 2 && box.y > 2 && box.br().x < size.width - 2 &&
		    box.br().y < size.height - 2 && box.width > 60)
			break;
	}
	ASSERT_LT(t, 6) << "the panel never came wholly into view";
	// It is centred where its centre projects (f = width, centre of the image).
	const cv::Vec3d c = scene.objectCentre(0, t);
	EXPECT_NEAR(box.x + box.width / 2.0, size.width * c[0] / c[2] + size.width / 2.0, 1.5);
	EXPECT_NEAR(box.y + box.height / 2.0, size.width * c[1] / c[2] + size.height / 2.0, 1.5);

	// Its frame is bright (240 in the texture; about 1.4% of the panel's
	// width, so a pixel or two here) around a darker photo.
	cv::Mat grey;
	cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
	auto rowsMean = [&](int inset) { // of the rows inset pixels inside the top and bottom
		double sum = 0;
		int count = 0;
		for (int x = box.x + inset; x < box.br().x - inset; ++x) {
			sum += grey.at<std::uint8_t>(box.y + inset, x) +
			       grey.at<std::uint8_t>(box.br().y - 1 - inset, x);
			count += 2;
		}
		return sum / count;
	};
	EXPECT_GT(std::max(rowsMean(0), rowsMean(1)), 215.0);
	const int margin = box.width / 12; // clear of the frame
	const cv::Rect interior(margin, margin, box.width - 2 * margin, box.height - 2 * margin);
	EXPECT_LT(cv::mean(grey(box)(interior))[0], 180.0);

	// ... and inside it is baboon.jpg's centre, cropped to the panel's
	// aspect (the panel's extent in the image), not stretched: compared,
	// blurred against the pyramid's filtering, with that crop resampled
	// onto the box.
	auto cropped = [&](const cv::Mat &photo) {
		const double aspect = static_cast<double>(box.width) / box.height;
		int w = photo.cols, h = photo.rows;
		if (w > h * aspect)
			w = static_cast<int>(std::lround(h * aspect));
		else
			h = static_cast<int>(std::lround(w / aspect));
		cv::Mat out;
		cv::resize(photo(cv::Rect((photo.cols - w) / 2, (photo.rows - h) / 2, w, h)), out,
		           box.size(), 0, 0, cv::INTER_AREA);
		return out;
	};
	auto blurred = [&](const cv::Mat &m) {
		cv::Mat out;
		cv::GaussianBlur(m(interior), out, cv::Size(), 2.0);
		return out;
	};
	const cv::Mat shown = blurred(frame(box));
	const double own = correlation(shown, blurred(cropped(cv::imread(files[1]))));
	EXPECT_GT(own, 0.9);
	// Another photo, or the same one stretched (a square crop), matches far worse.
	EXPECT_LT(correlation(shown, blurred(cropped(cv::imread(docPhoto("fruits.jpg"))))), 0.5);
	const cv::Mat baboon = cv::imread(files[1]);
	cv::Mat stretched;
	cv::resize(baboon, stretched, box.size(), 0, 0, cv::INTER_AREA);
	ASSERT_GT(static_cast<double>(box.width) / box.height, 1.5);
	EXPECT_LT(correlation(shown, blurred(stretched)), own - 0.1);
}

TEST(VirtualPhoto, TheSameOptionsRenderTheSameBytes)
{
	SKIP_WITHOUT_OPENCV_DOC();
	const VirtualSceneOptions options = photoOptions(11, 4, openCvDocTextures());
	VirtualView view = frontView(cv::Size(320, 180));
	view.position = 3;
	view.stepDeg = 4;
	std::vector<std::uint64_t> first;
	{
		const VirtualScene scene(options);
		for (double t = 0; t < 2; t += 0.25)
			first.push_back(fnv1a(scene.renderBgr(view, t)));
	}
	// Built again from the files (the first scene is gone, and its cache
	// entry with it), and rendered through a warm cache in every format.
	auto rebuilt = VirtualScene::create(options);
	ASSERT_TRUE(rebuilt) << rebuilt.error().message;
	std::vector<std::uint64_t> second;
	for (double t = 0; t < 2; t += 0.25)
		second.push_back(fnv1a(rebuilt->renderBgr(view, t)));
	EXPECT_EQ(first, second);
	for (PixelFormat f : { PixelFormat::Bgr8, PixelFormat::Mono8, PixelFormat::BayerRggb8 }) {
		VirtualRenderCache warm;
		const std::size_t bytes = timeslice::core::frameBytes(f, 320, 180);
		for (double t = 0; t < 2; t += 0.25) {
			std::vector<std::uint8_t> a(bytes), b(bytes);
			rebuilt->render(view, t, f, a.data(), warm);
			VirtualRenderCache cold;
			rebuilt->render(view, t, f, b.data(), cold);
			ASSERT_EQ(a, b) << "t=" << t;
		}
	}
	// Photos are not noise: the procedural scene of the same seed is other
	// bytes, and its colours are spread differently.
	const VirtualScene procedural(VirtualSceneOptions { 11, 4, {} });
	const cv::Mat photoFrame = rebuilt->renderBgr(view, 0.5);
	const cv::Mat noiseFrame = procedural.renderBgr(view, 0.5);
	EXPECT_GT(cv::norm(photoFrame, noiseFrame, cv::NORM_L1) / photoFrame.total(), 20.0);
	cv::Scalar photoMean, photoDev, noiseMean, noiseDev;
	cv::meanStdDev(photoFrame, photoMean, photoDev);
	cv::meanStdDev(noiseFrame, noiseMean, noiseDev);
	EXPECT_GT(cv::norm(photoMean - noiseMean) + cv::norm(photoDev - noiseDev), 10.0);
}

class VirtualPhotoFiles : public timeslice::test::ScratchDirTest
{
};

TEST_F(VirtualPhotoFiles, TheSceneCacheTellsPhotosApartByContent)
{
	SKIP_WITHOUT_OPENCV_DOC();
	auto copy = [&](const std::string &from, const fs::path &to) {
		fs::copy_file(from, to, fs::copy_options::overwrite_existing);
	};
	const fs::path panel = dir_ / "panel.jpg";
	const std::string back = docPhoto("building.jpg");
	copy(docPhoto("baboon.jpg"), panel);
	const VirtualScene baboon(photoOptions(3, 2, { back, panel.string() }));
	// The same name with other content, while the first scene lives.
	copy(docPhoto("fruits.jpg"), panel);
	const VirtualScene fruits(photoOptions(3, 2, { back, panel.string() }));
	const VirtualScene direct(photoOptions(3, 2, { back, docPhoto("fruits.jpg") }));
	const VirtualView view = frontView(cv::Size(320, 180));
	bool differs = false;
	for (double t = 0; t < 4; t += 0.5) {
		EXPECT_EQ(fnv1a(fruits.renderBgr(view, t)), fnv1a(direct.renderBgr(view, t)));
		differs = differs ||
		          fnv1a(fruits.renderBgr(view, t)) != fnv1a(baboon.renderBgr(view, t));
	}
	EXPECT_TRUE(differs);
	// Other photos, other order, another scene.
	const VirtualScene swapped(photoOptions(3, 2, { docPhoto("fruits.jpg"), back }));
	EXPECT_NE(fnv1a(swapped.renderBgr(view, 0)), fnv1a(direct.renderBgr(view, 0)));
}

TEST_F(VirtualPhotoFiles, AFileThatDoesNotLoadIsNamedWithItsCameraWhenOpening)
{
	// Written on the fly: needs no opencv-doc.
	cv::Mat tile(48, 64, CV_8UC3);
	cv::randu(tile, cv::Scalar::all(0), cv::Scalar::all(255));
	const fs::path good = dir_ / "good.png";
	ASSERT_TRUE(cv::imwrite(good.string(), tile));
	const fs::path missing = dir_ / "missing.jpg";
	const fs::path garbage = timeslice::test::writeFile(dir_ / "garbage.jpg", "not a JPEG");
	auto rigWith = [&](const std::string &textures) {
		return parseRig("version: 1\n"
		                "cameras:\n"
		                "  - id: left\n"
		                "    backend: virtual\n"
		                "    size: [64, 48]\n"
		                "    options:\n"
		                "      paced: false\n"
		                "      textures: " +
		                        textures + "\n",
		                "photo.yaml");
	};

	// A missing file, even after a good one: NotFound, at the option's line.
	auto rig = rigWith("[" + good.string() + ", " + missing.string() + "]");
	ASSERT_TRUE(rig) << rig.error().message;
	auto source = openSource(rig->cameras[0]);
	ASSERT_FALSE(source);
	EXPECT_EQ(source.error().code, ErrorCode::NotFound);
	const std::string &message = source.error().message;
	EXPECT_EQ(message.rfind("photo.yaml:8:", 0), 0u) << message;
	EXPECT_NE(message.find("camera 'left'"), std::string::npos) << message;
	EXPECT_NE(message.find(missing.string()), std::string::npos) << message;
	EXPECT_FALSE(virtualFrameBytes(rig->cameras[0], 0));

	// A file that is not an image: InvalidData, when the camera opens.
	rig = rigWith(garbage.string());
	ASSERT_TRUE(rig) << rig.error().message;
	EXPECT_TRUE(virtualSettings(rig->cameras[0])); // it exists
	source = openSource(rig->cameras[0]);
	ASSERT_FALSE(source);
	EXPECT_EQ(source.error().code, ErrorCode::InvalidData);
	EXPECT_NE(source.error().message.find("camera 'left'"), std::string::npos);
	EXPECT_NE(source.error().message.find(garbage.string()), std::string::npos)
	        << source.error().message;
	auto bytes = virtualFrameBytes(rig->cameras[0], 0);
	ASSERT_FALSE(bytes);
	EXPECT_EQ(bytes.error().code, ErrorCode::InvalidData);
	auto scene = VirtualScene::create(photoOptions(1, 1, { garbage.string() }));
	ASSERT_FALSE(scene);
	EXPECT_NE(scene.error().message.find(garbage.string()), std::string::npos);

	// Not a list of files.
	for (const char *bad : { "\"a.png,\"", "\"a.png,, b.png\"", "\"\"" }) {
		rig = rigWith(bad);
		ASSERT_TRUE(rig) << rig.error().message;
		auto settings = virtualSettings(rig->cameras[0]);
		ASSERT_FALSE(settings) << bad;
		EXPECT_EQ(settings.error().code, ErrorCode::InvalidArgument);
		EXPECT_NE(settings.error().message.find("option textures ="), std::string::npos)
		        << settings.error().message;
	}

	// A good one opens and delivers the ground truth, which is not the
	// procedural scene.
	rig = rigWith(good.string());
	ASSERT_TRUE(rig) << rig.error().message;
	auto settings = virtualSettings(rig->cameras[0]);
	ASSERT_TRUE(settings) << settings.error().message;
	EXPECT_EQ(settings->scene.textureFiles, std::vector<std::string> { good.string() });
	source = openSource(rig->cameras[0]);
	ASSERT_TRUE(source) << source.error().message;
	ASSERT_TRUE((*source)->start());
	auto frame = (*source)->next();
	ASSERT_TRUE(frame && *frame);
	EXPECT_EQ((*frame)->data, *virtualFrameBytes(rig->cameras[0], 0));
	CameraConfig procedural = rig->cameras[0];
	procedural.options.erase("textures");
	EXPECT_NE((*frame)->data, *virtualFrameBytes(procedural, 0));
}

TEST(VirtualPhoto, TheOpenCvDocSetAndThePhotoRig)
{
	// The set's names need no package; its files do.
	const auto set = openCvDocTextures();
	ASSERT_EQ(set.size(), 9u); // a background and eight panels (objects <= 8)
	for (const auto &path : set)
		EXPECT_EQ(fs::path(path).parent_path().string(),
		          "/usr/share/doc/opencv-doc/examples/data");
	auto rig = loadRig(timeslice::test::rigsDir() / "virtual-8cam-photo.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	ASSERT_EQ(rig->cameras.size(), 8u);
	for (const auto &camera : rig->cameras) {
		EXPECT_EQ(camera.options.at("textures"), "opencv-doc");
		EXPECT_DOUBLE_EQ(camera.rate, 25);
		EXPECT_EQ(camera.options.at("flash"), "400");
	}
	if (!haveOpenCvDoc()) {
		auto source = openSource(rig->cameras[0]);
		ASSERT_FALSE(source);
		EXPECT_EQ(source.error().code, ErrorCode::NotFound);
		EXPECT_NE(source.error().message.find("opencv-doc package"), std::string::npos);
		GTEST_SKIP() << "Debian's opencv-doc photos are not installed (" << set[0] << ")";
	}
	for (const char *option : { "opencv-doc", "[opencv-doc]" }) {
		CameraConfig c = rig->cameras[0];
		c.options["textures"] = option;
		auto settings = virtualSettings(c);
		ASSERT_TRUE(settings) << settings.error().message;
		EXPECT_EQ(settings->scene.textureFiles, set);
	}
	// Each camera opens and delivers its ground truth; the 60 ms flash at
	// 400 ms lights all of camera 0's frame 11 (exposed 420-460 ms).
	for (const auto &camera : rig->cameras) {
		auto source = openSource(camera);
		ASSERT_TRUE(source) << source.error().message;
		ASSERT_TRUE((*source)->start());
		auto frame = (*source)->next();
		ASSERT_TRUE(frame && *frame) << camera.id;
		EXPECT_EQ((*frame)->data, *virtualFrameBytes(camera, (*frame)->sequence))
		        << camera.id;
	}
	const auto dark = *virtualFrameBytes(rig->cameras[0], 8);
	const auto lit = *virtualFrameBytes(rig->cameras[0], 11);
	const cv::Mat d(180, 320, CV_8UC3, const_cast<std::uint8_t *>(dark.data()));
	const cv::Mat l(180, 320, CV_8UC3, const_cast<std::uint8_t *>(lit.data()));
	EXPECT_GT(cv::mean(l)[1], 1.3 * cv::mean(d)[1]);
}
