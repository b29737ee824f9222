// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Frames per second of the interpolation renderers: 2-, 3- and 4-image
// blends at 960x540, 1920x1080 and 3840x2160, the GL renderer (headless EGL:
// Mesa llvmpipe without a GPU, the GPU's driver with one) against the CPU
// reference in the same run. Upload (textures + meshes) and readback are
// timed apart from drawing. Prints a table (and writes it to --output).
//
//   build/bench/render_bench [--quick] [--sizes 960x540,1920x1080]
//                            [--images 2,3] [--seconds 1] [--output table.md]
//                            [--pair A.png B.png] [--no-feather] [--translation]
//
// The scene is synthetic, so the benchmark needs no files: textured views
// with a smooth camera motion (pan, zoom, parallax) and rigid objects moving
// across it (motion discontinuities, fold-overs). Fields from a real solve
// are less smooth, so the simplified mesh keeps more triangles there: the
// table's "tri %" column says how many were drawn, and --pair adds a real
// pair solved with the default preset.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "timeslice/core/image_io.h"
#include "timeslice/core/solver.h"
#include "timeslice/effects/gl_context.h"
#include "timeslice/effects/gl_renderer.h"
#include "timeslice/effects/interpolation.h"

using namespace timeslice;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point start)
{
	return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Views 0..n-1 of a synthetic scene and the fields between every pair;
/// with \p translation the views move as one (no objects, no zoom or
/// parallax), which the simplified mesh draws with the fewest triangles.
effects::BlendInput scene(cv::Size size, int n, bool translation = false)
{
	cv::RNG rng(1234);
	const double scale = size.width / 960.0;
	cv::Mat noise(size.height / 16 + 2, size.width / 16 + 2, CV_8UC3);
	rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(30), cv::Scalar::all(225));
	cv::Mat texture;
	cv::resize(noise, texture, size, 0, 0, cv::INTER_CUBIC);
	// Parallax: a smooth depth-like bump field, 1.5 px at 960 px width.
	cv::Mat bumps(6, 9, CV_32F);
	rng.fill(bumps, cv::RNG::UNIFORM, -1.5 * scale, 1.5 * scale);
	cv::Mat parallax;
	cv::resize(bumps, parallax, size, 0, 0, cv::INTER_CUBIC);

	struct Object {
		cv::Rect box;
		cv::Point2f motion; // per view step
		cv::Scalar colour;
	};
	std::vector<Object> objects;
	for (int k = 0; k < (translation ? 0 : 4); ++k)
		objects.push_back({ cv::Rect(int(rng.uniform(0.1, 0.7) * size.width),
		                             int(rng.uniform(0.1, 0.7) * size.height),
		                             int(size.width * 0.15), int(size.height * 0.2)),
		                    cv::Point2f(float(rng.uniform(-12.0, 12.0) * scale),
		                                float(rng.uniform(-6.0, 6.0) * scale)),
		                    cv::Scalar(rng.uniform(0, 255), rng.uniform(0, 255),
		                               rng.uniform(0, 255)) });
	// Background motion of one view step at p: pan + zoom + parallax.
	const cv::Point2f centre(size.width / 2.0f, size.height / 2.0f);
	auto background = [&](int x, int y) {
		if (translation)
			return cv::Vec2f(float(4.0 * scale), float(1.0 * scale));
		const float z = parallax.at<float>(y, x);
		return cv::Vec2f(float(4.0 * scale) + 0.004f * (x - centre.x) + z,
		                 float(1.0 * scale) + 0.004f * (y - centre.y) + 0.3f * z);
	};

	effects::BlendInput input;
	input.fields.assign(n, std::vector<cv::Mat>(n));
	for (int i = 0; i < n; ++i) {
		cv::Mat view = texture.clone();
		for (const Object &o : objects) {
			const cv::Rect box =
			        o.box + cv::Point(cvRound(o.motion.x * i), cvRound(o.motion.y * i));
			cv::rectangle(view, box, o.colour, cv::FILLED);
		}
		input.images.push_back(view);
		for (int j = 0; j < n; ++j) {
			if (i == j)
				continue;
			const float steps = float(j - i);
			cv::Mat field(size, CV_32FC2);
			for (int y = 0; y < size.height; ++y) {
				auto *f = field.ptr<cv::Vec2f>(y);
				for (int x = 0; x < size.width; ++x)
					f[x] = steps * background(x, y);
			}
			for (const Object &o : objects) {
				const cv::Rect box = (o.box + cv::Point(cvRound(o.motion.x * i),
				                                        cvRound(o.motion.y * i))) &
				                     cv::Rect(cv::Point(0, 0), size);
				field(box).setTo(
				        cv::Scalar(steps * o.motion.x, steps * o.motion.y));
			}
			input.fields[i][j] = field;
		}
	}
	return input;
}

/// Mean time of \p work over at least \p seconds (and at least 3 runs).
double timeIt(const std::function<void()> &work, double seconds)
{
	work(); // warm-up
	int runs = 0;
	const auto start = Clock::now();
	do {
		work();
		++runs;
	} while (runs < 3 || msSince(start) < seconds * 1000.0);
	return msSince(start) / runs;
}

struct Row {
	std::string size;
	int images = 0;
	std::string renderer;
	std::string scene; ///< "" (synthetic) or " (pair)"
	double trianglesPercent = 100.0;
	double uploadMs = 0.0, drawMs = 0.0, readbackMs = 0.0;
};

/// Images \p a and \p b resized to \p size, with the default solver's
/// fields both ways.
core::Result<effects::BlendInput> realPair(const std::string &a, const std::string &b,
                                           cv::Size size)
{
	auto first = core::readImage(a);
	if (!first)
		return std::unexpected(first.error());
	auto second = core::readImage(b);
	if (!second)
		return std::unexpected(second.error());
	cv::Mat imageA, imageB;
	cv::resize(*first, imageA, size, 0, 0, cv::INTER_AREA);
	cv::resize(*second, imageB, size, 0, 0, cv::INTER_AREA);
	auto solver = core::CorrespondenceSolver::create(core::SolverOptions {});
	if (!solver)
		return std::unexpected(solver.error());
	const auto start = Clock::now();
	auto fields = (*solver)->solve(imageA, imageB);
	if (!fields)
		return std::unexpected(fields.error());
	std::fprintf(stderr, "render_bench: solved the pair at %dx%d in %.0f ms\n", size.width,
	             size.height, msSince(start));
	return effects::pairInput(imageA, imageB, fields->flowAToB, fields->flowBToA,
	                          fields->validA, fields->validB);
}

std::vector<float> weightsFor(int n)
{
	// A point inside the simplex, not at its centre.
	std::vector<float> w(n);
	float sum = 0.0f;
	for (int i = 0; i < n; ++i)
		sum += (w[i] = float(i + 2));
	for (float &x : w)
		x /= sum;
	return w;
}

} // namespace

int main(int argc, char **argv)
{
	CLI::App app { "Interpolation renderer speed: GL (headless EGL) vs the CPU reference" };
	std::string sizesArg = "960x540,1920x1080", imagesArg = "2,3", output;
	double seconds = 1.0;
	bool quick = false, noCpu = false, noFeather = false;
	app.add_option("--sizes", sizesArg, "Output sizes, WxH,...")->capture_default_str();
	app.add_option("--images", imagesArg, "Images per blend, from 2 to 4, comma separated")
	        ->capture_default_str();
	app.add_option("--seconds", seconds, "Minimum time per measurement")->capture_default_str();
	app.add_option("--output", output, "Also write the table to this file");
	app.add_flag("--quick", quick, "One small case (960x540, 2 images), 0.2 s: a smoke run");
	app.add_flag("--no-cpu", noCpu, "Skip the CPU reference (e.g. at 4K on a GPU machine)");
	app.add_flag("--no-feather", noFeather, "Render without feathering (both renderers)");
	float tolerance = effects::GlRendererOptions {}.meshTolerance;
	app.add_option("--tolerance", tolerance,
	               "The simplified mesh's tolerance (GlRendererOptions::meshTolerance): "
	               "larger draws fewer triangles and departs further from the CPU reference")
	        ->capture_default_str()
	        ->check(CLI::Range(0.0f, 1.0f));
	bool translation = false;
	app.add_flag("--translation", translation,
	             "Also the synthetic views moved as one (a translation, drawn with a few "
	             "hundred triangles): rows marked (translation) show what the passes cost "
	             "per pixel, apart from the mesh");
	std::vector<std::string> pairFiles;
	app.add_option("--pair", pairFiles,
	               "Also a real pair A B, resized to each size and solved with the default "
	               "preset (e.g. opencv-doc's rubberwhale1.png rubberwhale2.png): rows "
	               "marked (pair)")
	        ->expected(2);
	CLI11_PARSE(app, argc, argv);
	if (quick) {
		sizesArg = "960x540";
		imagesArg = "2";
		seconds = 0.2;
	}

	std::vector<cv::Size> sizes;
	for (std::stringstream ss(sizesArg); ss.good();) {
		std::string item;
		std::getline(ss, item, ',');
		int w = 0, h = 0;
		if (std::sscanf(item.c_str(), "%dx%d", &w, &h) != 2 || w < 8 || h < 8) {
			std::fprintf(stderr, "render_bench: bad size '%s' (expected WxH)\n",
			             item.c_str());
			return 1;
		}
		sizes.emplace_back(w, h);
	}
	std::vector<int> counts;
	for (std::stringstream ss(imagesArg); ss.good();) {
		std::string item;
		std::getline(ss, item, ',');
		const int n = std::atoi(item.c_str());
		if (n < 2 || n > 4) {
			std::fprintf(stderr, "render_bench: images must be 2 to 4, got '%s'\n",
			             item.c_str());
			return 1;
		}
		counts.push_back(n);
	}

	effects::RenderOptions render;
	render.feather = !noFeather;

	auto context = effects::GlContext::createHeadless();
	std::string glName = "none";
	if (context)
		glName = (*context)->description();
	else
		std::fprintf(stderr, "render_bench: no GL (%s); CPU only\n",
		             context.error().message.c_str());
	std::fprintf(stderr, "render_bench: GL = %s, CPU threads = %d\n", glName.c_str(),
	             cv::getNumThreads());

	std::vector<Row> rows;
	// One blend: the CPU reference, then GL with the simplified and with the
	// full mesh, each timed apart.
	auto measure = [&](const std::string &sizeName, const std::string &scene,
	                   const effects::BlendInput &input) -> bool {
		const int n = int(input.images.size());
		const cv::Size size = input.images.front().size();
		const std::vector<float> weights = weightsFor(n);
		cv::Mat reference;
		if (!noCpu) {
			Row row { sizeName, n, "cpu" + scene, scene };
			row.drawMs = timeIt(
			        [&] {
				        auto out =
				                effects::interpolateImages(input, weights, render);
				        if (!out)
					        std::fprintf(stderr, "cpu: %s\n",
					                     out.error().message.c_str());
				        else
					        reference = *out;
			        },
			        seconds);
			rows.push_back(row);
		}
		if (!context)
			return true;
		for (float meshTolerance : { tolerance, 0.0f }) {
			effects::GlRendererOptions options;
			options.meshTolerance = meshTolerance;
			auto gl = effects::GlRenderer::create(options);
			if (!gl) {
				std::fprintf(stderr, "gl: %s\n", gl.error().message.c_str());
				return false;
			}
			Row row { sizeName, n,
				  (meshTolerance > 0.0f ? "gl" : "gl exact mesh") + scene };
			row.uploadMs = timeIt([&] { (void)(*gl)->setInput(input); }, 0.0);
			std::size_t triangles = 0;
			for (int i = 0; i < n; ++i)
				triangles += (*gl)->triangleCount(i);
			row.trianglesPercent = 100.0 * double(triangles) /
			                       (2.0 * n * (size.width + 1) * (size.height + 1));
			row.drawMs = timeIt(
			        [&] {
				        (void)(*gl)->draw(weights, render);
				        (*gl)->finish();
			        },
			        seconds);
			row.readbackMs = timeIt([&] { (void)(*gl)->readback(); }, seconds / 4);
			auto out = (*gl)->readback();
			if (out && !reference.empty()) {
				cv::Mat diff;
				cv::absdiff(*out, reference, diff);
				double worst = 0.0;
				cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
				std::fprintf(stderr,
				             "%s %d images %s: |GL - CPU| mean %.4f, max %.0f grey "
				             "levels\n",
				             sizeName.c_str(), n, row.renderer.c_str(),
				             cv::mean(diff.reshape(1))[0], worst);
			}
			rows.push_back(row);
		}
		return true;
	};

	for (const cv::Size size : sizes) {
		const std::string sizeName =
		        std::to_string(size.width) + "x" + std::to_string(size.height);
		for (int n : counts) {
			if (!measure(sizeName, "", scene(size, n)))
				return 1;
			if (translation &&
			    !measure(sizeName, " (translation)", scene(size, n, true)))
				return 1;
		}
		if (!pairFiles.empty()) {
			auto input = realPair(pairFiles[0], pairFiles[1], size);
			if (!input) {
				std::fprintf(stderr, "render_bench: %s\n",
				             input.error().message.c_str());
				return 1;
			}
			if (!measure(sizeName, " (pair)", *input))
				return 1;
		}
	}

	std::ostringstream table;
	table << "GL: " << glName << "; CPU reference on " << cv::getNumThreads()
	      << " threads; mesh tolerance " << tolerance << "\n\n";
	table << "| size | images | renderer | tri % | upload ms | draw ms | draw fps | readback "
	         "ms | fps with readback | vs CPU |\n";
	table << "|---|---|---|---|---|---|---|---|---|---|\n";
	for (const Row &row : rows) {
		double cpuMs = 0.0;
		for (const Row &r : rows)
			if (r.size == row.size && r.images == row.images && r.scene == row.scene &&
			    r.renderer == "cpu" + r.scene)
				cpuMs = r.drawMs;
		char line[512];
		std::snprintf(line, sizeof(line),
		              "| %s | %d | %s | %.0f | %.1f | %.2f | %.1f | %.2f | %.1f | %s |\n",
		              row.size.c_str(), row.images, row.renderer.c_str(),
		              row.trianglesPercent, row.uploadMs, row.drawMs, 1000.0 / row.drawMs,
		              row.readbackMs, 1000.0 / (row.drawMs + row.readbackMs),
		              cpuMs > 0.0 && row.renderer != "cpu" + row.scene
		                      ? (std::to_string(cpuMs / (row.drawMs + row.readbackMs))
		                                 .substr(0, 5) +
		                         "x")
		                                .c_str()
		                      : "-");
		table << line;
	}
	std::fputs(table.str().c_str(), stdout);
	if (!output.empty()) {
		std::ofstream file(output);
		file << table.str();
		if (!file) {
			std::fprintf(stderr, "render_bench: cannot write %s\n", output.c_str());
			return 1;
		}
	}
	return 0;
}
