// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/capture/virtual_scene.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <numbers>
#include <set>
#include <string_view>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace timeslice::capture {

namespace {

constexpr double kBackgroundZ = 10.0; // metres
constexpr double kBackgroundHalfW = 14.0;
constexpr double kBackgroundHalfH = 8.0;
const cv::Scalar kSky(90, 70, 50);
const cv::Size kBackgroundTexels(2048, 1170); // 73 texels per metre
constexpr int kPanelTexels = 384; // a procedural panel's texture, square
constexpr int kPanelBorder = 10; // its bright frame's line width (of kPanelTexels)
constexpr int kPanelPhotoMaxPx = 1024; // a longer panel photo is shrunk to this
constexpr int kCoarsestLevelPx = 16; // a photo pyramid stops above this size
/// Where Debian's opencv-doc package puts its sample images.
constexpr const char *kOpenCvDocData = "/usr/share/doc/opencv-doc/examples/data";

std::uint64_t splitmix(std::uint64_t x)
{
	x += 0x9e3779b97f4a7c15ull;
	x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
	x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
	return x ^ (x >> 31);
}

/// Smooth colour noise plus sharp-edged shapes: texture every matcher can lock onto.
cv::Mat makeTexture(cv::Size size, std::uint64_t seed, int shapes, int cell)
{
	cv::RNG rng(seed);
	cv::Mat noise(size.height / cell + 2, size.width / cell + 2, CV_8UC3);
	rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(30), cv::Scalar::all(225));
	cv::Mat image;
	cv::resize(noise, image, size, 0, 0, cv::INTER_CUBIC);
	for (int i = 0; i < shapes; ++i) {
		const cv::Scalar colour(rng.uniform(0, 255), rng.uniform(0, 255),
		                        rng.uniform(0, 255));
		const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
		const int r = rng.uniform(size.width / 40 + 3, size.width / 10 + 6);
		if (i % 3 == 0)
			cv::circle(image, c, r, colour, cv::FILLED, cv::LINE_AA);
		else if (i % 3 == 1)
			cv::rectangle(image, c - cv::Point(r, r / 2), c + cv::Point(r, r / 2),
			              colour, cv::FILLED);
		else
			cv::line(image, c - cv::Point(r, -r), c + cv::Point(r, -r), colour, 3,
			         cv::LINE_AA);
	}
	return image;
}

struct Panel {
	cv::Mat texture;
	/// Photo textures only: texture halved again and again (cv::pyrDown),
	/// drawn where a view sees the panel minified (see detailLevel).
	std::vector<cv::Mat> coarser;
	double halfW = 0.5, halfH = 0.5; // metres
	double ampX = 0, periodX = 1, phaseX = 0;
	double baseZ = 4, ampZ = 0, periodZ = 1, phaseZ = 0;
	double y = 0;
};

} // namespace

struct VirtualScene::Data {
	cv::Mat background;
	std::vector<cv::Mat> backgroundCoarser; ///< As Panel::coarser.
	std::vector<Panel> panels;
};

namespace {

std::uint64_t fnv1a(const std::vector<std::uint8_t> &bytes)
{
	std::uint64_t h = 1469598103934665603ull;
	for (const std::uint8_t b : bytes)
		h = (h ^ b) * 1099511628211ull;
	return h;
}

/// The bytes of \p path.
Result<std::vector<std::uint8_t>> readFile(const std::string &path)
{
	std::error_code ec;
	if (!std::filesystem::is_regular_file(path, ec))
		return core::makeError(ErrorCode::NotFound,
		                       "texture file '" + path +
		                               "' does not exist or is not a file");
	std::ifstream in(path, std::ios::binary);
	if (!in)
		return core::makeError(ErrorCode::NotFound,
		                       "texture file '" + path + "' cannot be opened");
	std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
	                                std::istreambuf_iterator<char>());
	if (in.bad())
		return core::makeError(ErrorCode::IoError,
		                       "texture file '" + path + "' could not be read to its end");
	return bytes;
}

/// Successive halvings of \p texture (cv::pyrDown: Gaussian-filtered, texel
/// i of a level centred on texel 2i of the one before) down to
/// kCoarsestLevelPx.
std::vector<cv::Mat> pyramidOf(const cv::Mat &texture)
{
	std::vector<cv::Mat> levels;
	const cv::Mat *finer = &texture;
	while (std::min(finer->cols, finer->rows) >= 2 * kCoarsestLevelPx) {
		cv::Mat next;
		cv::pyrDown(*finer, next);
		levels.push_back(std::move(next));
		finer = &levels.back();
	}
	return levels;
}

/// The background texture from \p photo: one photo pixel per texel (shrunk
/// first, INTER_AREA, only where the photo is larger than the texture in
/// both directions, to cover it), centred, mirrored about its edges
/// (BORDER_REFLECT_101, repeatedly where it is much smaller) to fill the
/// texture, and cropped to it.
cv::Mat backgroundFromPhoto(const cv::Mat &photo)
{
	const double cover = std::max(static_cast<double>(kBackgroundTexels.width) / photo.cols,
	                              static_cast<double>(kBackgroundTexels.height) / photo.rows);
	cv::Mat source = photo;
	if (cover < 1)
		cv::resize(photo, source, cv::Size(), cover, cover, cv::INTER_AREA);
	const int offsetX = (kBackgroundTexels.width - source.cols) / 2;
	const int offsetY = (kBackgroundTexels.height - source.rows) / 2;
	std::vector<int> columns(static_cast<std::size_t>(kBackgroundTexels.width));
	for (int x = 0; x < kBackgroundTexels.width; ++x)
		columns[static_cast<std::size_t>(x)] =
		        cv::borderInterpolate(x - offsetX, source.cols, cv::BORDER_REFLECT_101);
	cv::Mat texture(kBackgroundTexels, CV_8UC3);
	for (int y = 0; y < kBackgroundTexels.height; ++y) {
		const auto *src = source.ptr<cv::Vec3b>(
		        cv::borderInterpolate(y - offsetY, source.rows, cv::BORDER_REFLECT_101));
		auto *dst = texture.ptr<cv::Vec3b>(y);
		for (int x = 0; x < kBackgroundTexels.width; ++x)
			dst[x] = src[columns[static_cast<std::size_t>(x)]];
	}
	return texture;
}

/// A panel's texture from \p photo: its largest centred crop of the panel's
/// \p aspect (width / height), at the photo's resolution (shrunk, INTER_AREA,
/// only when longer than kPanelPhotoMaxPx), in a bright frame as wide,
/// relative to the texture, as a procedural panel's.
cv::Mat panelFromPhoto(const cv::Mat &photo, double aspect)
{
	int width = photo.cols, height = photo.rows;
	if (width > height * aspect)
		width = std::max(1, static_cast<int>(std::lround(height * aspect)));
	else
		height = std::max(1, static_cast<int>(std::lround(width / aspect)));
	cv::Mat texture =
	        photo(cv::Rect((photo.cols - width) / 2, (photo.rows - height) / 2, width, height))
	                .clone();
	if (const int longer = std::max(width, height); longer > kPanelPhotoMaxPx) {
		const double shrink = static_cast<double>(kPanelPhotoMaxPx) / longer;
		cv::Mat shrunk;
		cv::resize(texture, shrunk,
		           cv::Size(std::max(1, static_cast<int>(std::lround(width * shrink))),
		                    std::max(1, static_cast<int>(std::lround(height * shrink)))),
		           0, 0, cv::INTER_AREA);
		texture = shrunk;
	}
	const int border = std::max(
	        2,
	        static_cast<int>(std::lround(static_cast<double>(kPanelBorder) *
	                                     std::min(texture.cols, texture.rows) / kPanelTexels)));
	cv::rectangle(texture, cv::Rect(0, 0, texture.cols, texture.rows),
	              cv::Scalar(240, 240, 240), border);
	return texture;
}

/// What a scene is built from: equal keys build byte-identical scenes.
struct SceneKey {
	std::uint64_t seed = 0;
	int objects = 0;
	/// Each texture file's content: its size and 64-bit FNV-1a hash.
	std::vector<std::pair<std::size_t, std::uint64_t>> textures;

	auto operator<=>(const SceneKey &) const = default;
};

Result<std::shared_ptr<const VirtualScene::Data>> buildScene(const VirtualSceneOptions &options)
{
	SceneKey key { options.seed, options.objects, {} };
	std::vector<std::vector<std::uint8_t>> files;
	for (const auto &path : options.textureFiles) {
		auto bytes = readFile(path);
		if (!bytes)
			return std::unexpected(bytes.error());
		key.textures.emplace_back(bytes->size(), fnv1a(*bytes));
		files.push_back(std::move(*bytes));
	}
	// Scenes are shared by every camera of a process with the same settings:
	// the textures are the expensive part and are never changed. They are
	// keyed on the photos' contents, not their names, so a photo rewritten
	// between two cameras' openings is not mistaken for the old one.
	static std::mutex mutex;
	static std::map<SceneKey, std::weak_ptr<const VirtualScene::Data>> cache;
	const std::lock_guard lock(mutex);
	if (auto existing = cache[key].lock())
		return existing;
	std::vector<cv::Mat> photos;
	for (std::size_t i = 0; i < files.size(); ++i) {
		cv::Mat photo = cv::imdecode(files[i], cv::IMREAD_COLOR);
		if (photo.empty())
			return core::makeError(ErrorCode::InvalidData,
			                       "texture file '" + options.textureFiles[i] +
			                               "' is not an image OpenCV can decode");
		photos.push_back(std::move(photo));
	}
	auto data = std::make_shared<VirtualScene::Data>();
	if (photos.empty()) {
		data->background = makeTexture(kBackgroundTexels, options.seed, 60, 24);
	} else {
		data->background = backgroundFromPhoto(photos[0]);
		data->backgroundCoarser = pyramidOf(data->background);
	}
	cv::RNG rng(splitmix(options.seed));
	for (int k = 0; k < options.objects; ++k) {
		Panel p;
		if (photos.empty()) {
			p.texture = makeTexture(cv::Size(kPanelTexels, kPanelTexels),
			                        splitmix(options.seed + 101 * (k + 1)), 14, 12);
			// A bright frame makes each panel's silhouette (and so
			// occlusions) obvious.
			cv::rectangle(p.texture, cv::Rect(0, 0, kPanelTexels, kPanelTexels),
			              cv::Scalar(240, 240, 240), kPanelBorder);
		}
		p.halfW = rng.uniform(0.35, 0.6);
		p.halfH = rng.uniform(0.3, 0.55);
		// Panels sweep across one another at different depths, and their
		// depths cross too, so which one is in front changes over time.
		p.ampX = rng.uniform(0.8, 1.6);
		p.periodX = rng.uniform(3.0, 6.0);
		p.phaseX = rng.uniform(0.0, 2 * std::numbers::pi);
		p.baseZ = 3.2 + 0.5 * k;
		p.ampZ = rng.uniform(0.6, 1.1);
		p.periodZ = rng.uniform(2.5, 5.0);
		p.phaseZ = rng.uniform(0.0, 2 * std::numbers::pi);
		p.y = -0.5 + 1.0 * (k % 3) / 2.0 + rng.uniform(-0.1, 0.1);
		if (!photos.empty()) {
			// After the motion's draws, which so stay those of the
			// procedural scene: the photo is cropped to the panel's shape.
			p.texture = panelFromPhoto(
			        photos[static_cast<std::size_t>(k + 1) % photos.size()],
			        p.halfW / p.halfH);
			p.coarser = pyramidOf(p.texture);
		}
		data->panels.push_back(std::move(p));
	}
	cache[key] = data;
	return std::shared_ptr<const VirtualScene::Data>(std::move(data));
}

cv::Vec3d panelCentre(const Panel &p, double t)
{
	const double x = p.ampX * std::sin(2 * std::numbers::pi * t / p.periodX + p.phaseX);
	const double z =
	        p.baseZ + p.ampZ * std::sin(2 * std::numbers::pi * t / p.periodZ + p.phaseZ);
	return { x, p.y, z };
}

/// Homography from texture pixels of a plane (centre, half extents along
/// world x and y, facing -z) to image pixels of the view.
cv::Matx33d planeToImage(const VirtualView &view, const cv::Vec3d &centre, double halfW,
                         double halfH, cv::Size texture)
{
	cv::Matx33d camFromWorld;
	cv::Vec3d eye;
	view.pose(camFromWorld, eye);
	const double f = view.size.width;
	const cv::Matx33d k(f, 0, view.size.width / 2.0, 0, f, view.size.height / 2.0, 0, 0, 1);
	const double su = 2 * halfW / texture.width;
	const double sv = 2 * halfH / texture.height;
	const cv::Vec3d origin = centre - cv::Vec3d(halfW, halfH, 0) - eye;
	const cv::Matx33d plane(su, 0, origin[0], 0, sv, origin[1], 0, 0, origin[2]);
	return k * camFromWorld * plane;
}

/// Image-space bounding box of \p texture drawn through \p h, clipped to
/// \p size; empty when the plane is (partly) behind the camera or off-image.
cv::Rect projectedBox(const cv::Mat &texture, const cv::Matx33d &h, cv::Size size)
{
	const std::array<cv::Vec3d, 4> corners = { cv::Vec3d(0, 0, 1),
		                                   cv::Vec3d(texture.cols, 0, 1),
		                                   cv::Vec3d(texture.cols, texture.rows, 1),
		                                   cv::Vec3d(0, texture.rows, 1) };
	double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
	for (const auto &c : corners) {
		const cv::Vec3d p = h * c;
		if (p[2] <= 1e-6)
			return {};
		x0 = std::min(x0, p[0] / p[2]);
		y0 = std::min(y0, p[1] / p[2]);
		x1 = std::max(x1, p[0] / p[2]);
		y1 = std::max(y1, p[1] / p[2]);
	}
	const double lim = 1e7; // keeps the int conversion defined for near-degenerate views
	x0 = std::clamp(x0, -lim, lim);
	y0 = std::clamp(y0, -lim, lim);
	x1 = std::clamp(x1, -lim, lim);
	y1 = std::clamp(y1, -lim, lim);
	return cv::Rect(cv::Point(static_cast<int>(std::floor(x0)),
	                          static_cast<int>(std::floor(y0))),
	                cv::Point(static_cast<int>(std::ceil(x1)) + 1,
	                          static_cast<int>(std::ceil(y1)) + 1)) &
	       cv::Rect(0, 0, size.width, size.height);
}

/// The level of a texture's pyramid (0: the texture, L: coarser[L - 1],
/// 2^L texels of the texture per texel) whose texels come nearest one image
/// pixel at the centre of \p box where \p h (texture to image) draws it;
/// 0 without coarser levels.
int detailLevel(const cv::Matx33d &h, cv::Rect box, std::size_t coarserLevels)
{
	if (coarserLevels == 0)
		return 0;
	// The area of an image pixel in texels, from the Jacobian of the
	// inverse homography at the centre.
	const cv::Matx33d g = h.inv();
	const cv::Vec3d q =
	        g * cv::Vec3d(box.x + (box.width - 1) / 2.0, box.y + (box.height - 1) / 2.0, 1);
	if (!(std::abs(q[2]) > 1e-12))
		return 0;
	const double u = q[0] / q[2], v = q[1] / q[2];
	const double dudx = (g(0, 0) - u * g(2, 0)) / q[2], dudy = (g(0, 1) - u * g(2, 1)) / q[2];
	const double dvdx = (g(1, 0) - v * g(2, 0)) / q[2], dvdy = (g(1, 1) - v * g(2, 1)) / q[2];
	const double texelsPerPixel = std::sqrt(std::abs(dudx * dvdy - dudy * dvdx));
	if (!(texelsPerPixel > 1))
		return 0;
	return static_cast<int>(std::min<double>(static_cast<double>(coarserLevels),
	                                         std::round(std::log2(texelsPerPixel))));
}

/// Draws \p texture through \p h into the \p box of \p dst (transparent
/// outside the texture, or filled with the sky colour when \p opaque),
/// from the level of its pyramid (\p texture, then \p coarser) that
/// detailLevel() picks.
void drawPlane(cv::Mat &dst, const cv::Mat &texture, const std::vector<cv::Mat> &coarser,
               const cv::Matx33d &h, cv::Rect box, bool opaque)
{
	if (box.empty())
		return;
	const int level = detailLevel(h, box, coarser.size());
	const cv::Mat &source = level == 0 ? texture : coarser[static_cast<std::size_t>(level - 1)];
	const cv::Matx33d shift(1, 0, -box.x, 0, 1, -box.y, 0, 0, 1);
	cv::Matx33d toBox = shift * h;
	if (level > 0) {
		const double scale = std::ldexp(1.0, level); // texels of the texture per texel
		toBox = toBox * cv::Matx33d(scale, 0, 0, 0, scale, 0, 0, 0, 1);
	}
	cv::Mat roi = dst(box);
	cv::warpPerspective(source, roi, cv::Mat(toBox), box.size(), cv::INTER_LINEAR,
	                    opaque ? cv::BORDER_CONSTANT : cv::BORDER_TRANSPARENT, kSky);
}

bool sameView(const VirtualView &a, const VirtualView &b)
{
	return a.layout == b.layout && a.position == b.position && a.angleDeg == b.angleDeg &&
	       a.stepDeg == b.stepDeg && a.radiusM == b.radiusM && a.spacingM == b.spacingM &&
	       a.size == b.size && a.brightness == b.brightness && a.exposureS == b.exposureS;
}

std::array<std::uint8_t, 256> brightnessLut(double brightness)
{
	std::array<std::uint8_t, 256> lut {};
	for (int v = 0; v < 256; ++v)
		lut[static_cast<std::size_t>(v)] =
		        cv::saturate_cast<std::uint8_t>(std::lround(v * brightness));
	return lut;
}

/// Items separated by commas, optionally in brackets ("[500, 1520.5]"), each
/// trimmed of spaces; nothing when one is empty (",," or a trailing comma).
std::optional<std::vector<std::string_view>> splitList(std::string_view text)
{
	auto trim = [](std::string_view v) {
		while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front())))
			v.remove_prefix(1);
		while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back())))
			v.remove_suffix(1);
		return v;
	};
	std::string_view rest = trim(text);
	if (rest.size() >= 2 && rest.front() == '[' && rest.back() == ']')
		rest = trim(rest.substr(1, rest.size() - 2));
	std::vector<std::string_view> items;
	while (!rest.empty()) {
		const std::size_t comma = rest.find(',');
		const std::string_view item = trim(rest.substr(0, comma));
		if (item.empty())
			return std::nullopt;
		items.push_back(item);
		if (comma == std::string_view::npos)
			break;
		rest = rest.substr(comma + 1);
		if (trim(rest).empty())
			return std::nullopt; // a trailing comma
	}
	return items;
}

/// Numbers separated by commas, optionally in brackets ("[500, 1520.5]");
/// nothing when any is not a finite number.
std::optional<std::vector<double>> parseNumberList(const std::string &text)
{
	const auto items = splitList(text);
	if (!items)
		return std::nullopt;
	std::vector<double> values;
	for (const std::string_view item : *items) {
		double value = 0;
		const auto [end, ec] =
		        std::from_chars(item.data(), item.data() + item.size(), value);
		if (ec != std::errc() || end != item.data() + item.size() || !std::isfinite(value))
			return std::nullopt;
		values.push_back(value);
	}
	return values;
}

} // namespace

void VirtualView::pose(cv::Matx33d &camFromWorld, cv::Vec3d &centreInWorld) const
{
	if (layout == RigLayout::Line) {
		camFromWorld = cv::Matx33d::eye();
		centreInWorld = cv::Vec3d(position * spacingM, 0, 0);
		return;
	}
	const double theta = (angleDeg ? *angleDeg : position * stepDeg) * std::numbers::pi / 180.0;
	// On a circle of radius r around the pivot (0, 0, r), looking at it.
	centreInWorld =
	        cv::Vec3d(radiusM * std::sin(theta), 0, radiusM - radiusM * std::cos(theta));
	const double c = std::cos(theta), s = std::sin(theta);
	camFromWorld = cv::Matx33d(c, 0, s, 0, 1, 0, -s, 0, c);
}

double VirtualFlash::litFraction(double timeS, double exposureS) const
{
	double f = 0;
	if (exposureS <= 0) {
		for (const double onset : onsetsS)
			if (timeS >= onset && timeS < onset + durationS)
				f += 1;
		return f;
	}
	const double from = timeS - exposureS / 2, to = timeS + exposureS / 2;
	for (const double onset : onsetsS) {
		const double end = onset + durationS;
		if (from >= onset && to <= end)
			f += 1; // exactly: the window lies inside the pulse
		else if (to > onset && from < end)
			f += (std::min(to, end) - std::max(from, onset)) / exposureS;
	}
	return f;
}

std::vector<std::string> openCvDocTextures()
{
	static const char *const names[] = { "building.jpg",  "baboon.jpg", "fruits.jpg",
		                             "butterfly.jpg", "board.jpg",  "home.jpg",
		                             "aero1.jpg",     "messi5.jpg", "squirrel_cls.jpg" };
	std::vector<std::string> paths;
	for (const char *name : names)
		paths.push_back(std::string(kOpenCvDocData) + "/" + name);
	return paths;
}

VirtualScene::VirtualScene(std::shared_ptr<const Data> data, VirtualFlash flash)
    : data_(std::move(data)), flash_(std::move(flash))
{}

VirtualScene::VirtualScene(const VirtualSceneOptions &options) : flash_(options.flash)
{
	auto data = buildScene(options);
	if (!data) {
		// A broken precondition (see the header): there is no scene to render.
		std::fprintf(stderr, "VirtualScene: %s\n", data.error().message.c_str());
		std::abort();
	}
	data_ = std::move(*data);
}

Result<VirtualScene> VirtualScene::create(const VirtualSceneOptions &options)
{
	auto data = buildScene(options);
	if (!data)
		return std::unexpected(data.error());
	return VirtualScene(std::move(*data), options.flash);
}

const VirtualFlash &VirtualScene::flash() const
{
	return flash_;
}

int VirtualScene::objectCount() const
{
	return static_cast<int>(data_->panels.size());
}

cv::Vec3d VirtualScene::objectCentre(int index, double timeS) const
{
	return panelCentre(data_->panels[static_cast<std::size_t>(index)], timeS);
}

namespace {

/// Converts \p box of \p bgr into \p format at the same place in \p out
/// (rows of \p width samples). \p box has even x and y for Bayer.
void convertRegion(const cv::Mat &bgr, cv::Rect box, PixelFormat format,
                   const std::array<std::uint8_t, 256> &lut, bool identity, std::uint8_t *out,
                   int width)
{
	const cv::Mat lutMat(1, 256, CV_8U, const_cast<std::uint8_t *>(lut.data()));
	switch (format) {
	case PixelFormat::Bgr8: {
		cv::Mat dst = core::frameMat(format, width, bgr.rows, out)(box);
		if (identity)
			bgr(box).copyTo(dst);
		else
			cv::LUT(bgr(box), lutMat, dst);
		break;
	}
	case PixelFormat::Mono8: {
		cv::Mat dst = core::frameMat(format, width, bgr.rows, out)(box);
		cv::cvtColor(bgr(box), dst, cv::COLOR_BGR2GRAY);
		if (!identity)
			cv::LUT(dst, lutMat, dst);
		break;
	}
	case PixelFormat::BayerRggb8:
		// RGGB: even rows R G R G ..., odd rows G B G B ...
		for (int y = box.y; y < box.y + box.height; ++y) {
			const std::uint8_t *src = bgr.ptr<std::uint8_t>(y);
			std::uint8_t *row =
			        out + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
			const int even = (y % 2 == 0) ? 2 : 1; // channel sampled at even x
			const int odd = (y % 2 == 0) ? 1 : 0; // and at odd x
			for (int x = box.x; x + 1 < box.x + box.width; x += 2) {
				row[x] = lut[src[3 * x + even]];
				row[x + 1] = lut[src[3 * x + 3 + odd]];
			}
		}
		break;
	}
}

} // namespace

void VirtualScene::render(const VirtualView &view, double timeS, PixelFormat format,
                          std::uint8_t *out, VirtualRenderCache &cache) const
{
	renderLit(view, timeS, format, out, cache,
	          flash_.gain * flash_.litFraction(timeS, view.exposureS));
}

void VirtualScene::renderLit(const VirtualView &view, double timeS, PixelFormat format,
                             std::uint8_t *out, VirtualRenderCache &cache, double flashGain) const
{
	const cv::Size size = view.size;
	const auto lut = brightnessLut(view.brightness);
	const bool identity = view.brightness == 1.0;
	const cv::Rect all(0, 0, size.width, size.height);
	// The background and the cameras do not move: render it once per view.
	// The cache holds it unlit, so a flash never outlives its frame.
	if (!cache.valid_ || !sameView(cache.view_, view) || cache.format_ != format) {
		cache.backgroundBgr_.create(size, CV_8UC3);
		drawPlane(cache.backgroundBgr_, data_->background, data_->backgroundCoarser,
		          planeToImage(view, cv::Vec3d(0, 0, kBackgroundZ), kBackgroundHalfW,
		                       kBackgroundHalfH, data_->background.size()),
		          all, true);
		cache.backgroundOut_.resize(core::frameBytes(format, size.width, size.height));
		convertRegion(cache.backgroundBgr_, all, format, lut, identity,
		              cache.backgroundOut_.data(), size.width);
		cache.backgroundBgr_.copyTo(cache.bgr_);
		cache.view_ = view;
		cache.format_ = format;
		cache.valid_ = true;
	}

	// Painter's algorithm in the camera's depth: farthest panel first.
	cv::Matx33d camFromWorld;
	cv::Vec3d eye;
	view.pose(camFromWorld, eye);
	struct Draw {
		double depth;
		int index;
		cv::Matx33d h;
		cv::Rect box;
	};
	std::vector<Draw> draws;
	cv::Rect dirty;
	for (int k = 0; k < objectCount(); ++k) {
		const Panel &p = data_->panels[static_cast<std::size_t>(k)];
		const cv::Vec3d centre = objectCentre(k, timeS);
		const cv::Matx33d h =
		        planeToImage(view, centre, p.halfW, p.halfH, p.texture.size());
		const cv::Rect box = projectedBox(p.texture, h, size);
		if (box.empty())
			continue;
		draws.push_back(Draw { (camFromWorld * (centre - eye))[2], k, h, box });
		dirty = dirty.empty() ? box : (dirty | box);
	}
	std::sort(draws.begin(), draws.end(), [](const Draw &a, const Draw &b) {
		return a.depth > b.depth || (a.depth == b.depth && a.index < b.index);
	});
	if (flashGain != 0) {
		// A flash lights every pixel: compose and convert the whole frame,
		// with the flash in the exposure's table. Outside this frame's
		// panels the working image may hold an earlier frame's panels, so
		// it starts again from the background.
		cache.backgroundBgr_.copyTo(cache.bgr_);
		for (const auto &d : draws) {
			const Panel &p = data_->panels[static_cast<std::size_t>(d.index)];
			drawPlane(cache.bgr_, p.texture, p.coarser, d.h, d.box, false);
		}
		convertRegion(cache.bgr_, all, format,
		              brightnessLut(view.brightness * (1 + flashGain)), false, out,
		              size.width);
		return;
	}
	std::memcpy(out, cache.backgroundOut_.data(), cache.backgroundOut_.size());
	if (dirty.empty())
		return;
	// Only the panels' region changes: redo it from the background up.
	if (format == PixelFormat::BayerRggb8) {
		const int x0 = dirty.x & ~1, y0 = dirty.y & ~1;
		dirty = cv::Rect(x0, y0, dirty.x + dirty.width - x0, dirty.y + dirty.height - y0) &
		        all;
	}
	cache.backgroundBgr_(dirty).copyTo(cache.bgr_(dirty));
	for (const auto &d : draws) {
		const Panel &p = data_->panels[static_cast<std::size_t>(d.index)];
		drawPlane(cache.bgr_, p.texture, p.coarser, d.h, d.box, false);
	}
	convertRegion(cache.bgr_, dirty, format, lut, identity, out, size.width);
}

cv::Mat VirtualScene::renderBgr(const VirtualView &view, double timeS, bool withFlash) const
{
	cv::Mat out(view.size, CV_8UC3);
	VirtualRenderCache cache;
	renderLit(view, timeS, PixelFormat::Bgr8, out.data, cache,
	          withFlash ? flash_.gain * flash_.litFraction(timeS, view.exposureS) : 0.0);
	return out;
}

double VirtualTiming::timeOf(std::uint64_t sequence) const
{
	double jitter = 0;
	if (jitterS > 0) {
		const std::uint64_t bits = splitmix(seed ^ splitmix(sequence));
		const double u = static_cast<double>(bits >> 11) * 0x1.0p-53; // [0, 1)
		jitter = (2 * u - 1) * jitterS;
	}
	return startOffsetS + static_cast<double>(sequence) / rate + jitter;
}

std::int64_t VirtualTiming::deviceNsOf(std::uint64_t sequence) const
{
	return static_cast<std::int64_t>(std::llround(timeOf(sequence) * 1e9));
}

std::uint64_t VirtualCameraSettings::sequenceOf(std::uint64_t index) const
{
	return skipEvery == 0 ? index : index + index / skipEvery;
}

Result<VirtualCameraSettings> virtualSettings(const CameraConfig &config)
{
	static const std::set<std::string> known = {
		"seed",  "objects",         "layout",     "step_deg",   "radius_m",   "spacing_m",
		"paced", "start_offset_ms", "jitter_us",  "fail_after", "skip_every", "buffers",
		"flash", "flash_ms",        "flash_gain", "textures"
	};
	for (const auto &[key, value] : config.options)
		if (!known.contains(key)) {
			std::string list;
			for (const auto &k : known)
				list += (list.empty() ? "" : ", ") + k;
			return core::makeError(ErrorCode::InvalidArgument,
			                       config.locate("options." + key).prefix() +
			                               "camera '" + config.id +
			                               "': unknown virtual option '" + key +
			                               "' (known: " + list + ")");
		}
	auto bad = [&](const std::string &key, const std::string &what) {
		return core::makeError(ErrorCode::InvalidArgument,
		                       config.locate("options." + key).prefix() + "camera '" +
		                               config.id + "': " + what);
	};
	VirtualCameraSettings s;
	s.format = config.format;
	s.view.size = cv::Size(config.width, config.height);
	s.view.position = config.position;
	s.view.angleDeg = config.angleDeg;
	s.view.brightness = (config.exposureUs > 0 ? config.exposureUs / 10000.0 : 1.0) *
	                    (config.gain > 0 ? std::pow(10.0, config.gain / 20.0) : 1.0);
	s.view.exposureS = config.exposureUs > 0 ? config.exposureUs / 1e6
	                   : config.rate > 0     ? 1.0 / config.rate
	                                         : 0.0;
	double seed = 7, objects = 4, offsetMs = 0, jitterUs = 0, failAfter = 0, skipEvery = 0,
	       buffers = 4, flashMs = s.scene.flash.durationS * 1000;
	struct NumberOption {
		const char *key;
		double *value;
		double lo, hi;
	};
	const NumberOption numbers[] = {
		{ "seed", &seed, 0, 4294967295.0 },
		{ "objects", &objects, 0, 8 },
		{ "step_deg", &s.view.stepDeg, -45, 45 },
		{ "radius_m", &s.view.radiusM, 0.5, 100 },
		{ "spacing_m", &s.view.spacingM, -10, 10 },
		{ "start_offset_ms", &offsetMs, -1e6, 1e6 },
		{ "jitter_us", &jitterUs, 0, 1e6 },
		{ "fail_after", &failAfter, 0, 1e12 },
		{ "skip_every", &skipEvery, 0, 1e12 },
		{ "buffers", &buffers, 1, 1024 },
		{ "flash_ms", &flashMs, 1e-3, 1e6 },
		{ "flash_gain", &s.scene.flash.gain, -1, 1000 },
	};
	for (const auto &n : numbers) {
		auto v = config.numberOption(n.key, *n.value);
		if (!v)
			return std::unexpected(v.error());
		if (!(*v >= n.lo && *v <= n.hi))
			return bad(n.key, std::string("option ") + n.key + " = " +
			                          std::to_string(*v) + " is out of range (" +
			                          std::to_string(n.lo) + ".." +
			                          std::to_string(n.hi) + ")");
		*n.value = *v;
	}
	if (const auto it = config.options.find("layout"); it != config.options.end()) {
		if (it->second == "arc")
			s.view.layout = RigLayout::Arc;
		else if (it->second == "line")
			s.view.layout = RigLayout::Line;
		else
			return bad("layout", "layout '" + it->second + "' is unknown (arc, line)");
	}
	if (const auto it = config.options.find("paced"); it != config.options.end()) {
		if (it->second == "true")
			s.paced = true;
		else if (it->second == "false")
			s.paced = false;
		else
			return bad("paced",
			           "paced must be true or false, not '" + it->second + "'");
	}
	if (const auto it = config.options.find("flash"); it != config.options.end()) {
		auto onsets = parseNumberList(it->second);
		if (!onsets || onsets->empty())
			return bad("flash", "option flash = '" + it->second +
			                            "' is not a list of onset times in ms (e.g. "
			                            "\"500, 1520.5\")");
		for (const double ms : *onsets)
			s.scene.flash.onsetsS.push_back(ms / 1000.0);
	}
	if (const auto it = config.options.find("textures"); it != config.options.end()) {
		const auto files = splitList(it->second);
		if (!files || files->empty())
			return bad("textures",
			           "option textures = '" + it->second +
			                   "' is not a list of image files (e.g. \"a.jpg, "
			                   "b.jpg\") or opencv-doc");
		for (const std::string_view file : *files) {
			const bool named = file == "opencv-doc";
			const auto paths = named ? openCvDocTextures()
			                         : std::vector<std::string> { std::string(file) };
			for (const auto &path : paths) {
				std::error_code ec;
				if (!std::filesystem::is_regular_file(path, ec))
					return core::makeError(
					        ErrorCode::NotFound,
					        config.locate("options.textures").prefix() +
					                "camera '" + config.id +
					                "': texture file '" + path +
					                "' does not exist" +
					                (named ? " (the opencv-doc set needs "
					                         "Debian's "
					                         "opencv-doc package)"
					                       : ""));
				s.scene.textureFiles.push_back(path);
			}
		}
	}
	s.scene.flash.durationS = flashMs / 1000.0;
	s.scene.seed = static_cast<std::uint64_t>(seed);
	s.scene.objects = static_cast<int>(objects);
	s.timing.rate = config.rate;
	s.timing.startOffsetS = offsetMs / 1000.0;
	s.timing.jitterS = jitterUs / 1e6;
	// Each camera jitters differently, reproducibly: from the scene seed and its id.
	std::uint64_t idHash = 1469598103934665603ull;
	for (unsigned char c : config.id)
		idHash = (idHash ^ c) * 1099511628211ull;
	s.timing.seed = splitmix(s.scene.seed ^ idHash);
	if (config.rate > 0 && s.timing.jitterS >= 0.5 / config.rate)
		return bad("jitter_us", "jitter of " + std::to_string(jitterUs) +
		                                " us would reorder frames at " +
		                                std::to_string(config.rate) +
		                                " frames/s (keep it under half a frame interval)");
	s.failAfter = static_cast<std::uint64_t>(failAfter);
	s.skipEvery = static_cast<std::uint64_t>(skipEvery);
	s.buffers = static_cast<std::uint64_t>(buffers);
	return s;
}

Result<VirtualScene> virtualScene(const CameraConfig &config, const VirtualSceneOptions &options)
{
	auto scene = VirtualScene::create(options);
	if (!scene)
		return core::makeError(scene.error().code,
		                       config.locate("options.textures").prefix() + "camera '" +
		                               config.id + "': " + scene.error().message);
	return scene;
}

Result<std::vector<std::uint8_t>> virtualFrameBytes(const CameraConfig &config,
                                                    std::uint64_t sequence)
{
	auto settings = virtualSettings(config);
	if (!settings)
		return std::unexpected(settings.error());
	auto scene = virtualScene(config, settings->scene);
	if (!scene)
		return std::unexpected(scene.error());
	std::vector<std::uint8_t> bytes(
	        core::frameBytes(config.format, config.width, config.height));
	VirtualRenderCache cache;
	scene->render(settings->view, settings->timing.timeOf(sequence), config.format,
	              bytes.data(), cache);
	return bytes;
}

} // namespace timeslice::capture
