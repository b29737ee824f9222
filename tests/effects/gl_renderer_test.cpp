// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/gl_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video.hpp>

#include "test_support.h"
#include "timeslice/core/image_io.h"
#include "timeslice/core/solver.h"
#include "timeslice/effects/gl_context.h"
#include "timeslice/effects/interpolation.h"

namespace timeslice::effects {
namespace {

using test::constantField;
using test::realisticField;
using test::texturedImage;

/// One headless context for the whole suite (creating one costs ~50 ms).
class GlTest : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		auto context = GlContext::createHeadless();
		if (!context) {
			skipReason_ = context.error().message;
			return;
		}
		context_ = std::move(*context);
		std::printf("GL: %s\n", context_->description().c_str());
	}
	static void TearDownTestSuite() { context_.reset(); }

	void SetUp() override
	{
		if (!context_)
			GTEST_SKIP() << "no OpenGL context: " << skipReason_;
	}

	static std::unique_ptr<GlRenderer> renderer(const GlRendererOptions &options = {})
	{
		auto r = GlRenderer::create(options);
		EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
		return r ? std::move(*r) : nullptr;
	}

	static std::unique_ptr<GlContext> context_;
	static std::string skipReason_;
};

std::unique_ptr<GlContext> GlTest::context_;
std::string GlTest::skipReason_;

/// Per-channel absolute difference statistics in grey levels.
struct Difference {
	double mean = 0.0;
	double p99 = 0.0;
	double max = 0.0;
};

Difference compare(const cv::Mat &a, const cv::Mat &b)
{
	cv::Mat diff;
	cv::absdiff(a, b, diff);
	std::vector<uint8_t> values(diff.datastart, diff.dataend);
	Difference d;
	d.mean = cv::mean(diff.reshape(1))[0];
	std::sort(values.begin(), values.end());
	d.p99 = values[std::size_t(0.99 * double(values.size() - 1))];
	d.max = values.back();
	return d;
}

TEST_F(GlTest, ExactMeshMatchesTheCpuReferenceOnSyntheticLayers)
{
	const cv::Size size(320, 240);
	GlRendererOptions exact;
	exact.meshTolerance = 0.0f;
	auto gl = renderer(exact);
	ASSERT_TRUE(gl);
	std::vector<WarpLayer> layers(3);
	const float weights[] = { 0.5f, 0.3f, 0.2f };
	for (int i = 0; i < 3; ++i) {
		layers[i].image = texturedImage(size, 10 + i);
		layers[i].displacement = realisticField(size, 20 + i, 4.0f);
		layers[i].weight = weights[i];
	}
	auto cpu = renderLayers(layers);
	ASSERT_TRUE(cpu.has_value()) << cpu.error().message;
	auto out = gl->renderLayers(layers);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	const Difference d = compare(*cpu, *out);
	std::printf("exact: mean %.4f p99 %.0f max %.0f\n", d.mean, d.p99, d.max);
	// README's tolerance for the GL renderer against the CPU reference.
	EXPECT_LE(d.mean, 0.02);
	EXPECT_LE(d.p99, 1.0);
	EXPECT_LE(d.max, 2.0);

	GlRendererOptions simplified;
	auto gl2 = renderer(simplified);
	auto out2 = gl2->renderLayers(layers);
	ASSERT_TRUE(out2.has_value()) << out2.error().message;
	const Difference d2 = compare(*cpu, *out2);
	std::printf("simplified: mean %.4f p99 %.0f max %.0f, triangles %zu of %d\n", d2.mean,
	            d2.p99, d2.max, gl2->triangleCount(0), 2 * 321 * 241);
	EXPECT_LT(d2.mean, 1.0);
	EXPECT_LT(d2.p99, 4.0);
}

/// A real pair (Debian opencv-doc's RubberWhale) with fields from the default
/// solver preset, solved once for the suite.
struct SolvedPair {
	cv::Mat a, b;
	core::FieldPair fields;
};

const SolvedPair *rubberWhale()
{
	static const std::optional<SolvedPair> pair = []() -> std::optional<SolvedPair> {
		const auto dir = test::opencvSamples();
		if (dir.empty())
			return std::nullopt;
		auto a = core::readImage(dir / "rubberwhale1.png");
		auto b = core::readImage(dir / "rubberwhale2.png");
		if (!a || !b)
			return std::nullopt;
		core::SolverOptions options;
		auto solver = core::CorrespondenceSolver::create(options);
		if (!solver)
			return std::nullopt;
		auto fields = (*solver)->solve(*a, *b);
		if (!fields)
			return std::nullopt;
		return SolvedPair { *a, *b, *fields };
	}();
	return pair ? &*pair : nullptr;
}

TEST_F(GlTest, RealPairWithSolvedFieldsAgreesWithTheCpuReference)
{
	const SolvedPair *pair = rubberWhale();
	if (!pair)
		GTEST_SKIP() << "opencv-doc's rubberwhale1/2.png not installed";
	auto input = pairInput(pair->a, pair->b, pair->fields.flowAToB, pair->fields.flowBToA,
	                       pair->fields.validA, pair->fields.validB);
	ASSERT_TRUE(input.has_value()) << input.error().message;
	GlRendererOptions exact;
	exact.meshTolerance = 0.0f;
	for (const GlRendererOptions &options : { GlRendererOptions {}, exact }) {
		auto gl = renderer(options);
		ASSERT_TRUE(gl);
		ASSERT_TRUE(gl->setInput(*input).has_value());
		for (float alpha : { 0.25f, 0.5f, 0.75f }) {
			const float weights[] = { 1.0f - alpha, alpha };
			auto cpu = interpolatePair(pair->a, pair->b, pair->fields.flowAToB,
			                           pair->fields.flowBToA, pair->fields.validA,
			                           pair->fields.validB, alpha);
			ASSERT_TRUE(cpu.has_value()) << cpu.error().message;
			auto out = gl->render(weights);
			ASSERT_TRUE(out.has_value()) << out.error().message;
			const Difference d = compare(*cpu, *out);
			std::printf("tolerance %.4f alpha %.2f: mean %.4f p99 %.0f max %.0f "
			            "(triangles %zu + %zu of %d each)\n",
			            options.meshTolerance, alpha, d.mean, d.p99, d.max,
			            gl->triangleCount(0), gl->triangleCount(1),
			            2 * (pair->a.cols + 1) * (pair->a.rows + 1));
			// README's tolerances: the simplified mesh about 0.02 on average
			// (at most 0.025), the full mesh at most 0.02; both at most 1 at
			// the 99th percentile and 2 anywhere.
			const double meanBound = options.meshTolerance > 0.0f ? 0.025 : 0.02;
			EXPECT_LE(d.mean, meanBound) << "alpha " << alpha;
			EXPECT_LE(d.p99, 1.0) << "alpha " << alpha;
			EXPECT_LE(d.max, 2.0) << "alpha " << alpha;
		}
	}
}

TEST_F(GlTest, ThreeViewsWithSolvedFieldsAgreeWithTheCpuReference)
{
	const auto data = test::dataDir();
	const auto dir = data / "templering";
	if (data.empty() || !std::filesystem::exists(dir / "templeR0003.png"))
		GTEST_SKIP() << "templering not found (set TIMESLICE_DATA)";
	BlendInput input;
	for (const char *name : { "templeR0001.png", "templeR0002.png", "templeR0003.png" }) {
		auto image = core::readImage(dir / name);
		ASSERT_TRUE(image.has_value()) << image.error().message;
		input.images.push_back(*image);
	}
	input.fields.assign(3, std::vector<cv::Mat>(3));
	core::SolverOptions options;
	options.preset = core::Preset::Flow; // fields from all three pairs, quickly
	auto solver = core::CorrespondenceSolver::create(options);
	ASSERT_TRUE(solver.has_value());
	for (int i = 0; i < 3; ++i)
		for (int j = i + 1; j < 3; ++j) {
			auto fields = (*solver)->solve(input.images[i], input.images[j]);
			ASSERT_TRUE(fields.has_value()) << fields.error().message;
			input.fields[i][j] = fields->flowAToB;
			input.fields[j][i] = fields->flowBToA;
		}
	auto gl = renderer();
	ASSERT_TRUE(gl);
	ASSERT_TRUE(gl->setInput(input).has_value());
	const float weights[] = { 0.2f, 0.5f, 0.3f };
	auto cpu = interpolateImages(input, weights);
	ASSERT_TRUE(cpu.has_value()) << cpu.error().message;
	auto out = gl->render(weights);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	const Difference d = compare(*cpu, *out);
	std::printf("templering 1-3: mean %.4f p99 %.0f max %.0f\n", d.mean, d.p99, d.max);
	EXPECT_LT(d.mean, 1.0);
	EXPECT_LT(d.p99, 4.0);
}

/// Three textured images with smooth, different fields between all of them.
BlendInput syntheticViews(cv::Size size, int count)
{
	BlendInput input;
	input.fields.assign(count, std::vector<cv::Mat>(count));
	for (int i = 0; i < count; ++i) {
		input.images.push_back(texturedImage(size, 40 + i));
		for (int j = 0; j < count; ++j)
			if (i != j)
				input.fields[i][j] = realisticField(size, 50 + 7 * i + j, 3.0f);
	}
	return input;
}

TEST_F(GlTest, UnitWeightReproducesThatImageExactly)
{
	const BlendInput input = syntheticViews(cv::Size(200, 150), 3);
	auto gl = renderer();
	ASSERT_TRUE(gl);
	ASSERT_TRUE(gl->setInput(input).has_value());
	for (int i = 0; i < 3; ++i) {
		float weights[3] = { 0.0f, 0.0f, 0.0f };
		weights[i] = 1.0f;
		auto out = gl->render(weights);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		EXPECT_EQ(cv::norm(*out, input.images[i], cv::NORM_INF), 0.0) << "image " << i;
	}
}

TEST_F(GlTest, WeightsAreHonoured)
{
	// Zero motion: the blend is the weighted average, pixel by pixel.
	const cv::Size size(160, 120);
	BlendInput input;
	input.fields.assign(3, std::vector<cv::Mat>(3));
	for (int i = 0; i < 3; ++i) {
		input.images.push_back(texturedImage(size, 60 + i));
		for (int j = 0; j < 3; ++j)
			if (i != j)
				input.fields[i][j] = constantField(size, 0.0f, 0.0f);
	}
	auto gl = renderer();
	ASSERT_TRUE(gl);
	ASSERT_TRUE(gl->setInput(input).has_value());
	const float weights[] = { 0.2f, 0.3f, 0.5f };
	auto out = gl->render(weights);
	ASSERT_TRUE(out.has_value()) << out.error().message;
	cv::Mat expected(size, CV_32FC3, cv::Scalar::all(0));
	for (int i = 0; i < 3; ++i) {
		cv::Mat f;
		input.images[i].convertTo(f, CV_32FC3);
		expected += weights[i] * f;
	}
	cv::Mat got;
	out->convertTo(got, CV_32FC3);
	EXPECT_LE(cv::norm(got, expected, cv::NORM_INF), 0.5 + 1e-3);

	// With motion, 2-, 3- and 4-image blends match the CPU reference.
	for (int n = 2; n <= 4; ++n) {
		const BlendInput views = syntheticViews(cv::Size(200, 150), n);
		std::vector<float> w(n, 1.0f / float(n));
		w[0] += 1.0f - [&] {
			float sum = 0.0f;
			for (float x : w)
				sum += x;
			return sum;
		}();
		ASSERT_TRUE(gl->setInput(views).has_value());
		auto cpu = interpolateImages(views, w);
		ASSERT_TRUE(cpu.has_value()) << cpu.error().message;
		auto result = gl->render(w);
		ASSERT_TRUE(result.has_value()) << result.error().message;
		const Difference d = compare(*cpu, *result);
		EXPECT_LT(d.mean, 1.0) << n << " images";
		EXPECT_LT(d.p99, 4.0) << n << " images";
	}
}

/// A disk moving over a textured background: a fold-over at its front edge.
struct DiskScene {
	BlendInput input;
	cv::Mat discontinuity; ///< CV_8U, 255 within 2 px of the disk's outline in a, b or between.
};

DiskScene diskScene()
{
	const cv::Size size(240, 180);
	const cv::Point centre(100, 90), shift(24, 6);
	const int radius = 40;
	DiskScene scene;
	cv::Mat a = texturedImage(size, 70, 0);
	cv::Mat b = a.clone();
	cv::Mat disk = texturedImage(size, 71, 0);
	cv::Mat maskA(size, CV_8U, cv::Scalar(0)), maskB(size, CV_8U, cv::Scalar(0));
	cv::circle(maskA, centre, radius, 255, cv::FILLED);
	cv::circle(maskB, centre + shift, radius, 255, cv::FILLED);
	cv::Mat shifted;
	const cv::Mat translation = (cv::Mat_<double>(2, 3) << 1, 0, shift.x, 0, 1, shift.y);
	cv::warpAffine(disk, shifted, translation, size);
	disk.copyTo(a, maskA);
	shifted.copyTo(b, maskB);
	cv::Mat ab = constantField(size, 0, 0), ba = constantField(size, 0, 0);
	ab.setTo(cv::Scalar(shift.x, shift.y), maskA);
	ba.setTo(cv::Scalar(-shift.x, -shift.y), maskB);
	scene.input.images = { a, b };
	scene.input.fields = { { cv::Mat(), ab }, { ba, cv::Mat() } };
	// Every place the warped outline can be at alpha in [0, 1]: the swept
	// band between the two outlines, widened by the feathering reach.
	scene.discontinuity = cv::Mat(size, CV_8U, cv::Scalar(0));
	for (int k = 0; k <= 24; ++k) {
		const cv::Point c = centre + cv::Point(shift.x * k / 24, shift.y * k / 24);
		cv::circle(scene.discontinuity, c, radius, 255, 9);
	}
	return scene;
}

/// A background that pans and zooms, and rectangles moving faster in both
/// directions: straight discontinuities that tear on one side of each
/// rectangle and fold on the other, and a border that moves.
BlendInput tearsAndFolds(cv::Size size)
{
	const cv::Mat a = texturedImage(size, 80, 0);
	const cv::Point2f centre(size.width / 2.0f, size.height / 2.0f);
	cv::Mat background(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			background.at<cv::Vec2f>(y, x) = cv::Vec2f(3.0f + 0.01f * (x - centre.x),
			                                           -1.0f + 0.01f * (y - centre.y));
	cv::Mat ab = background.clone(), ba = background * -1.0;
	const cv::Rect boxes[] = { { 60, 50, 120, 90 }, { 300, 140, 110, 80 } };
	const cv::Vec2f motion[] = { { 9.0f, 2.0f }, { -7.0f, -3.0f } };
	cv::Mat b = a.clone();
	for (int k = 0; k < 2; ++k) {
		ab(boxes[k]).setTo(cv::Scalar(motion[k][0], motion[k][1]));
		const cv::Rect moved = boxes[k] + cv::Point(int(motion[k][0]), int(motion[k][1]));
		ba(moved).setTo(cv::Scalar(-motion[k][0], -motion[k][1]));
		a(boxes[k]).copyTo(b(moved));
	}
	BlendInput input;
	input.images = { a, b };
	input.fields = { { cv::Mat(), ab }, { ba, cv::Mat() } };
	return input;
}

TEST_F(GlTest, SimplifiedMeshAgreesPixelForPixelAtTearsAndFolds)
{
	// The simplified mesh (strips across tears, fans elsewhere) may move the
	// output by about its tolerance, so no pixel by more than a few grey
	// levels, not just on average.
	const cv::Size size(480, 272);
	const BlendInput input = tearsAndFolds(size);
	auto gl = renderer();
	ASSERT_TRUE(gl);
	ASSERT_TRUE(gl->setInput(input).has_value());
	for (float alpha : { 0.3f, 0.5f, 0.8f }) {
		const float weights[] = { 1.0f - alpha, alpha };
		auto cpu = interpolateImages(input, weights);
		ASSERT_TRUE(cpu.has_value()) << cpu.error().message;
		auto out = gl->render(weights);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		const Difference d = compare(*cpu, *out);
		std::printf("tears and folds, alpha %.1f: mean %.4f p99 %.0f max %.0f "
		            "(triangles %zu + %zu of %d each)\n",
		            alpha, d.mean, d.p99, d.max, gl->triangleCount(0), gl->triangleCount(1),
		            2 * (size.width + 1) * (size.height + 1));
		EXPECT_LE(d.max, 3.0) << "alpha " << alpha;
	}
}

/// Sum of squared Laplacian responses inside \p mask: how jagged the edges are.
double edgeEnergy(const cv::Mat &image, const cv::Mat &mask)
{
	cv::Mat grey, laplacian;
	cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
	cv::Laplacian(grey, laplacian, CV_32F);
	cv::Mat squared = laplacian.mul(laplacian);
	return cv::sum(squared.setTo(0, ~mask))[0];
}

TEST_F(GlTest, FeatheringIsLocalAndSmoothsFoldOvers)
{
	const DiskScene scene = diskScene();
	auto gl = renderer();
	ASSERT_TRUE(gl);
	ASSERT_TRUE(gl->setInput(scene.input).has_value());
	RenderOptions sharp;
	sharp.feather = false;
	const float weights[] = { 0.5f, 0.5f };
	auto feathered = gl->render(weights);
	ASSERT_TRUE(feathered.has_value()) << feathered.error().message;
	auto unfeathered = gl->render(weights, sharp);
	ASSERT_TRUE(unfeathered.has_value()) << unfeathered.error().message;

	cv::Mat changed;
	cv::absdiff(*feathered, *unfeathered, changed);
	cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
	const cv::Mat away = ~scene.discontinuity;
	EXPECT_EQ(cv::countNonZero(changed & away), 0)
	        << "feathering changed pixels away from the motion discontinuity";
	EXPECT_GT(cv::countNonZero(changed & scene.discontinuity), 50);
	const double before = edgeEnergy(*unfeathered, scene.discontinuity);
	const double after = edgeEnergy(*feathered, scene.discontinuity);
	std::printf("edge energy at the fold-over: %.0f unfeathered, %.0f feathered\n", before,
	            after);
	EXPECT_LT(after, 0.8 * before);

	// The CPU reference feathers the same pixels.
	auto cpu = interpolateImages(scene.input, weights);
	ASSERT_TRUE(cpu.has_value());
	const Difference d = compare(*cpu, *feathered);
	EXPECT_LT(d.mean, 1.0);
	EXPECT_LT(d.p99, 4.0);
}

TEST_F(GlTest, QuadDerivativesGiveTheSameMarks)
{
	// Marks from the neighbour inside each 2x2 quad by fine derivatives
	// against marks from four fetches: the same output, bit for bit, on a
	// scene with many marks, at an even size and at an odd one (whose last
	// column and row have quads that reach beyond the image).
	GlRendererOptions fetched;
	fetched.quadDerivatives = false;
	auto derivatives = renderer();
	auto fetches = renderer(fetched);
	ASSERT_TRUE(derivatives && fetches);
	for (const cv::Size size : { cv::Size(480, 272), cv::Size(481, 273) }) {
		const BlendInput input = tearsAndFolds(size);
		ASSERT_TRUE(derivatives->setInput(input).has_value());
		ASSERT_TRUE(fetches->setInput(input).has_value());
		RenderOptions sharp;
		sharp.feather = false;
		for (float alpha : { 0.3f, 0.5f }) {
			const float weights[] = { 1.0f - alpha, alpha };
			auto a = derivatives->render(weights);
			auto b = fetches->render(weights);
			auto unfeathered = fetches->render(weights, sharp);
			ASSERT_TRUE(a && b && unfeathered);
			cv::Mat diff, feathered;
			cv::absdiff(*a, *b, diff);
			cv::absdiff(*b, *unfeathered, feathered);
			const int changed = cv::countNonZero(feathered.reshape(1));
			std::printf("%dx%d, alpha %.1f: %d channel values feathered, %d differ\n",
			            size.width, size.height, alpha, changed,
			            cv::countNonZero(diff.reshape(1)));
			EXPECT_GT(changed, 1000);
			EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0)
			        << size.width << "x" << size.height << ", alpha " << alpha;
		}
	}
}

TEST_F(GlTest, FasterPixelsWinAtFoldOvers)
{
	// Warped all the way by its field, image a's disk covers the background
	// it moves over (the background does not move: slower, behind), so it
	// lands exactly where image b has it.
	const DiskScene scene = diskScene();
	auto gl = renderer();
	ASSERT_TRUE(gl);
	std::vector<WarpLayer> layers(1);
	layers[0].image = scene.input.images[0];
	layers[0].displacement = scene.input.fields[0][1];
	layers[0].weight = 1.0f;
	RenderOptions sharp;
	sharp.feather = false;
	auto moved = gl->renderLayers(layers, sharp);
	ASSERT_TRUE(moved.has_value()) << moved.error().message;
	cv::Mat inner(moved->size(), CV_8U, cv::Scalar(0));
	cv::circle(inner, cv::Point(124, 96), 37, 255, cv::FILLED);
	cv::Mat diff;
	cv::absdiff(*moved, scene.input.images[1], diff);
	cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
	EXPECT_EQ(cv::countNonZero((diff > 0) & inner), 0);
	EXPECT_GT(cv::countNonZero(inner), 4000);
}

TEST_F(GlTest, RejectsBadInput)
{
	auto gl = renderer();
	ASSERT_TRUE(gl);
	const BlendInput good = syntheticViews(cv::Size(64, 48), 2);
	const float half[] = { 0.5f, 0.5f };

	auto draw = gl->draw(half);
	ASSERT_FALSE(draw.has_value());
	EXPECT_NE(draw.error().message.find("before setInput"), std::string::npos);

	BlendInput sizes = good;
	sizes.images[1] = texturedImage(cv::Size(65, 48), 1);
	auto r = gl->setInput(sizes);
	ASSERT_FALSE(r.has_value());
	EXPECT_NE(r.error().message.find("image 1"), std::string::npos) << r.error().message;

	BlendInput fieldSize = good;
	fieldSize.fields[0][1] = constantField(cv::Size(64, 40), 0, 0);
	r = gl->setInput(fieldSize);
	ASSERT_FALSE(r.has_value());
	EXPECT_NE(r.error().message.find("field 0->1"), std::string::npos) << r.error().message;

	BlendInput nan = good;
	nan.fields[1][0] = nan.fields[1][0].clone();
	nan.fields[1][0].at<cv::Vec2f>(7, 5)[1] = std::numeric_limits<float>::quiet_NaN();
	r = gl->setInput(nan);
	ASSERT_FALSE(r.has_value());
	EXPECT_NE(r.error().message.find("(5, 7)"), std::string::npos) << r.error().message;

	BlendInput one = good;
	one.images.resize(1);
	EXPECT_FALSE(gl->setInput(one).has_value());

	ASSERT_TRUE(gl->setInput(good).has_value());
	const float notOne[] = { 0.5f, 0.6f };
	auto w = gl->draw(notOne);
	ASSERT_FALSE(w.has_value());
	EXPECT_NE(w.error().message.find("sum to 1"), std::string::npos) << w.error().message;
	const float negative[] = { 1.5f, -0.5f };
	EXPECT_FALSE(gl->draw(negative).has_value());
	const float three[] = { 0.2f, 0.3f, 0.5f };
	EXPECT_FALSE(gl->draw(three).has_value());
	RenderOptions badOptions;
	badOptions.connectednessRadius = 0;
	EXPECT_FALSE(gl->draw(half, badOptions).has_value());

	BlendInput missing = good;
	missing.fields[0][1] = cv::Mat();
	ASSERT_TRUE(gl->setInput(missing).has_value()); // allowed until both weights are positive
	EXPECT_TRUE(gl->render(std::vector<float> { 0.0f, 1.0f }).has_value());
	auto m = gl->draw(half);
	ASSERT_FALSE(m.has_value());
	EXPECT_NE(m.error().message.find("field 0->1"), std::string::npos) << m.error().message;

	GlRendererOptions badMesh;
	badMesh.blockSize = 3;
	EXPECT_FALSE(GlRenderer::create(badMesh).has_value());
	for (int maxBlock : { 2, 48, 512 }) {
		GlRendererOptions badTree;
		badTree.blockSize = 4;
		badTree.maxBlockSize = maxBlock; // below 4, not 4 * 2^k, above 256
		auto created = GlRenderer::create(badTree);
		ASSERT_FALSE(created.has_value()) << maxBlock;
		EXPECT_NE(created.error().message.find("maxBlockSize"), std::string::npos)
		        << created.error().message;
	}
	GlRendererOptions oneLevel;
	oneLevel.blockSize = 4;
	oneLevel.maxBlockSize = 4;
	EXPECT_TRUE(GlRenderer::create(oneLevel).has_value());
}

TEST_F(GlTest, TinyImagesMatchTheCpuReference)
{
	auto gl = renderer();
	ASSERT_TRUE(gl);
	for (const cv::Size size :
	     { cv::Size(1, 1), cv::Size(2, 1), cv::Size(3, 5), cv::Size(17, 9) }) {
		BlendInput input = syntheticViews(size, 2);
		const float weights[] = { 0.4f, 0.6f };
		ASSERT_TRUE(gl->setInput(input).has_value()) << size;
		auto out = gl->render(weights);
		ASSERT_TRUE(out.has_value()) << out.error().message;
		auto cpu = interpolateImages(input, weights);
		ASSERT_TRUE(cpu.has_value());
		EXPECT_LE(cv::norm(*out, *cpu, cv::NORM_INF), 1.0) << size;
	}
}

TEST_F(GlTest, AffineMotionNeedsFewTriangles)
{
	const cv::Size size(330, 250);
	cv::Mat zoom(size, CV_32FC2);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x)
			zoom.at<cv::Vec2f>(y, x) =
			        cv::Vec2f(0.03f * (x - 165) - 0.01f * (y - 125) + 2.5f,
			                  0.01f * (x - 165) + 0.03f * (y - 125));
	std::vector<WarpLayer> layers(1);
	layers[0].image = texturedImage(size, 80);
	layers[0].displacement = zoom;
	layers[0].weight = 1.0f;
	GlRendererOptions exact;
	exact.meshTolerance = 0.0f;
	auto full = renderer(exact);
	auto simple = renderer();
	ASSERT_TRUE(full && simple);
	auto a = full->renderLayers(layers);
	auto b = simple->renderLayers(layers);
	ASSERT_TRUE(a.has_value() && b.has_value());
	const std::size_t fullCount = full->triangleCount(0);
	EXPECT_EQ(fullCount, std::size_t(2 * 331 * 251));
	std::printf("affine zoom: %zu of %zu triangles\n", simple->triangleCount(0), fullCount);
	EXPECT_LT(simple->triangleCount(0) * 5, fullCount);
	// A watertight simplified mesh covers every pixel the full one covers.
	const Difference d = compare(*a, *b);
	EXPECT_LT(d.mean, 0.05);
	EXPECT_LE(d.max, 2.0);
}

TEST_F(GlTest, OutputDoesNotDependOnTheThreadCount)
{
	const BlendInput input = syntheticViews(cv::Size(200, 150), 3);
	const float weights[] = { 0.3f, 0.3f, 0.4f };
	cv::Mat results[2];
	for (int threads : { 1, 2 }) {
		cv::setNumThreads(threads);
		auto gl = renderer();
		ASSERT_TRUE(gl);
		ASSERT_TRUE(gl->setInput(input).has_value());
		auto out = gl->render(weights);
		ASSERT_TRUE(out.has_value());
		results[threads - 1] = *out;
	}
	cv::setNumThreads(-1);
	EXPECT_EQ(cv::norm(results[0], results[1], cv::NORM_INF), 0.0);
}

TEST_F(GlTest, ARendererGivenOneInputAfterAnotherMatchesAFreshOne)
{
	// The renderer keeps its textures and host buffers from one input to
	// the next. A sequence that shrinks and grows the image count, changes
	// the size, adds confidence, switches to layers (one field per image)
	// and to an image without any field must give, at every step, exactly
	// what a new renderer gives for that input alone.
	const cv::Size small(120, 90), large(150, 110);
	BlendInput four = syntheticViews(small, 4);
	BlendInput two = syntheticViews(small, 2);
	std::swap(two.images[0], two.images[1]); // other content in the same slots
	BlendInput still = two;
	still.fields[0][1] = cv::Mat(); // image 0 is drawn as it is
	BlendInput three = syntheticViews(large, 3);
	BlendInput confident = syntheticViews(large, 3);
	for (int i = 0; i < 3; ++i) {
		cv::Mat c(large, CV_32F);
		cv::randu(c, 0.0f, 1.0f);
		confident.confidence.push_back(c);
	}
	std::vector<WarpLayer> layers(2);
	for (int i = 0; i < 2; ++i) {
		layers[i].image = texturedImage(small, 70 + i);
		layers[i].weight = 0.5f;
	}
	layers[0].displacement = realisticField(small, 71, 3.0f);
	layers[1].displacement = constantField(small, 0.0f, 0.0f);

	// The simplified mesh's index lists grow and shrink from input to
	// input; the full mesh's stay the size of the image.
	GlRendererOptions exact;
	exact.meshTolerance = 0.0f;
	for (const GlRendererOptions &options : { GlRendererOptions {}, exact }) {
		SCOPED_TRACE(options.meshTolerance > 0.0f ? "simplified mesh" : "full mesh");
		auto reused = renderer(options);
		ASSERT_TRUE(reused);
		auto fresh = [&](auto &&draw) {
			auto gl = renderer(options);
			return gl ? draw(*gl) : core::Result<cv::Mat>(cv::Mat());
		};
		auto expectSame = [&](auto &&draw, const char *step) {
			auto got = draw(*reused);
			auto want = fresh(draw);
			ASSERT_TRUE(got.has_value()) << step << ": " << got.error().message;
			ASSERT_TRUE(want.has_value() && !want->empty()) << step;
			EXPECT_EQ(cv::norm(*got, *want, cv::NORM_INF), 0.0) << step;
		};
		auto blend = [](const BlendInput &input, std::vector<float> weights) {
			return [&input, weights](GlRenderer &gl) -> core::Result<cv::Mat> {
				if (auto ok = gl.setInput(input); !ok)
					return std::unexpected(ok.error());
				return gl.render(weights);
			};
		};
		expectSame(blend(four, { 0.1f, 0.2f, 0.3f, 0.4f }), "4 images");
		expectSame(blend(two, { 0.7f, 0.3f }), "2 images, same size");
		expectSame(blend(still, { 1.0f, 0.0f }), "an image without fields");
		expectSame(blend(two, { 0.6f, 0.4f }), "its fields back");
		expectSame(blend(three, { 0.2f, 0.5f, 0.3f }), "3 images, larger");
		expectSame(blend(confident, { 0.2f, 0.5f, 0.3f }), "3 images with confidence");
		expectSame([&](GlRenderer &gl) { return gl.renderLayers(layers); }, "2 layers");
		expectSame(blend(four, { 0.4f, 0.3f, 0.2f, 0.1f }), "4 images again");
	}
}

} // namespace
} // namespace timeslice::effects
