// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-view A B [C D]: a real-time viewer of the interpolation between
// 2 to 4 images along a line (views of a rig, or frames of a take). The
// fields between neighbours are solved at start; dragging the mouse (or the
// arrow keys) moves the position, and the window title shows the frame rate.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <GL/glcorearb.h>
#include <GLFW/glfw3.h>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "timeslice/core/image_io.h"
#include "timeslice/effects/gl_renderer.h"
#include "timeslice/effects/interpolation.h"

using namespace timeslice;

namespace {

struct ViewArgs {
	std::vector<std::filesystem::path> images;
	double position = 0.5;
	int sweep = 0;
	std::filesystem::path screenshot;
	bool noFeather = false;
	float meshTolerance = effects::GlRendererOptions {}.meshTolerance;
	std::string renderer = "auto";
	app::SolveArgs solve;
};

/// State the GLFW callbacks change.
struct ViewState {
	double position = 0.0; ///< In [0, N - 1]: image k at k.
	double maxPosition = 1.0;
	bool dragging = false;
	double dragX = 0.0, dragPosition = 0.0;
	int width = 1;
};

ViewState *stateOf(GLFWwindow *window)
{
	return static_cast<ViewState *>(glfwGetWindowUserPointer(window));
}

void onMouseButton(GLFWwindow *window, int button, int action, int)
{
	ViewState *state = stateOf(window);
	if (button != GLFW_MOUSE_BUTTON_LEFT)
		return;
	state->dragging = action == GLFW_PRESS;
	glfwGetCursorPos(window, &state->dragX, nullptr);
	state->dragPosition = state->position;
}

void onCursor(GLFWwindow *window, double x, double)
{
	ViewState *state = stateOf(window);
	if (!state->dragging)
		return;
	// A drag across the whole window moves from the first to the last image.
	const double moved = (x - state->dragX) / std::max(state->width, 1) * state->maxPosition;
	state->position = std::clamp(state->dragPosition + moved, 0.0, state->maxPosition);
}

void onKey(GLFWwindow *window, int key, int, int action, int)
{
	ViewState *state = stateOf(window);
	if (action == GLFW_RELEASE)
		return;
	if (key == GLFW_KEY_ESCAPE || key == GLFW_KEY_Q)
		glfwSetWindowShouldClose(window, GLFW_TRUE);
	const double step = 0.02 * state->maxPosition;
	if (key == GLFW_KEY_LEFT)
		state->position = std::max(0.0, state->position - step);
	if (key == GLFW_KEY_RIGHT)
		state->position = std::min(state->maxPosition, state->position + step);
}

/// Weights of image k and k + 1 for a position on the line.
std::vector<float> weightsAt(double position, std::size_t count)
{
	std::vector<float> w(count, 0.0f);
	const std::size_t k = std::min<std::size_t>(std::size_t(position), count - 2);
	const float t = float(std::clamp(position - double(k), 0.0, 1.0));
	w[k] = 1.0f - t;
	w[k + 1] = t;
	return w;
}

struct GlfwSession {
	bool ok = false;
	GlfwSession() { ok = glfwInit() == GLFW_TRUE; }
	~GlfwSession()
	{
		if (ok)
			glfwTerminate();
	}
};

std::string glfwError()
{
	const char *description = nullptr;
	glfwGetError(&description);
	return description ? description : "unknown GLFW error";
}

int run(const ViewArgs &args)
{
	const std::size_t n = args.images.size();
	effects::BlendInput input;
	input.fields.assign(n, std::vector<cv::Mat>(n));
	input.confidence.assign(n, cv::Mat());
	for (std::size_t k = 0; k + 1 < n; ++k) {
		const std::string prefix =
		        "solve " + std::to_string(k + 1) + "-" + std::to_string(k + 2) + ": ";
		auto solved =
		        app::solvePair(args.images[k], args.images[k + 1], args.solve, prefix);
		if (!solved)
			return app::fail(solved.error());
		if (k == 0)
			input.images.push_back(solved->a);
		input.images.push_back(solved->b);
		auto pair = effects::pairInput(solved->a, solved->b, solved->fields.flowAToB,
		                               solved->fields.flowBToA, solved->fields.validA,
		                               solved->fields.validB);
		if (!pair)
			return app::fail(pair.error());
		input.fields[k][k + 1] = pair->fields[0][1];
		input.fields[k + 1][k] = pair->fields[1][0];
		// An image between two others has a confidence from each solve; the
		// smaller one is the cautious choice.
		for (int side = 0; side < 2; ++side) {
			cv::Mat &c = input.confidence[k + side];
			c = c.empty() ? pair->confidence[side] : cv::min(c, pair->confidence[side]);
		}
	}
	if (auto ok = input.check(); !ok)
		return app::fail(ok.error());

	GlfwSession glfw;
	if (!glfw.ok)
		return app::fail("cannot start GLFW (is there a display? use xvfb-run for none): " +
		                 glfwError());
	glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
	glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
	glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
	glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
	const cv::Size size = input.images.front().size();
	// Fit the window on a 1920x1080 screen; the GL output is scaled to it.
	const double fit = std::min({ 1.0, 1800.0 / size.width, 1000.0 / size.height });
	const int windowWidth = std::max(1, int(size.width * fit));
	const int windowHeight = std::max(1, int(size.height * fit));
	GLFWwindow *window =
	        glfwCreateWindow(windowWidth, windowHeight, "timeslice-view", nullptr, nullptr);
	if (!window)
		return app::fail("cannot open an OpenGL 3.3 core window: " + glfwError());
	glfwMakeContextCurrent(window);
	glfwSwapInterval(0); // show the renderer's own rate, not the display's

	// GL renders straight into a texture; the CPU reference (faster than
	// software GL on a machine without a GPU) renders into host memory and
	// the frame is uploaded into a texture of the same layout.
	const auto *glName = reinterpret_cast<const char *>(glGetString(GL_RENDERER));
	const std::string rendererName = glName ? glName : "";
	const bool softwareGl = rendererName.find("llvmpipe") != std::string::npos ||
	                        rendererName.find("softpipe") != std::string::npos ||
	                        rendererName.find("swrast") != std::string::npos;
	const bool onCpu = args.renderer == "cpu" || (args.renderer == "auto" && softwareGl);
	effects::GlRendererOptions glOptions;
	glOptions.meshTolerance = args.meshTolerance;
	auto renderer = effects::GlRenderer::create(glOptions);
	if (!renderer)
		return app::fail(renderer.error());
	GLuint cpuTexture = 0;
	cv::Mat cpuFrame;
	if (onCpu) {
		glGenTextures(1, &cpuTexture);
		glBindTexture(GL_TEXTURE_2D, cpuTexture);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
		glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, size.width, size.height, 0, GL_BGR,
		             GL_UNSIGNED_BYTE, nullptr);
		if (args.renderer == "auto")
			std::fprintf(
			        stderr,
			        "view: GL is software here (%s): the CPU reference renderer is "
			        "faster, using it (--renderer gl forces GL)\n",
			        rendererName.c_str());
		std::fprintf(stderr, "view: CPU reference renderer; %zu images %dx%d\n", n,
		             size.width, size.height);
	} else {
		if (auto ok = (*renderer)->setInput(input); !ok)
			return app::fail(ok.error());
		std::fprintf(stderr, "view: %s; %zu images %dx%d, upload %.0f ms\n",
		             (*renderer)->description().c_str(), n, size.width, size.height,
		             (*renderer)->timings().uploadMs);
	}

	ViewState state;
	state.maxPosition = double(n - 1);
	state.position = std::clamp(args.position, 0.0, state.maxPosition);
	glfwSetWindowUserPointer(window, &state);
	glfwSetMouseButtonCallback(window, onMouseButton);
	glfwSetCursorPosCallback(window, onCursor);
	glfwSetKeyCallback(window, onKey);

	// The renderer's output texture, read through a framebuffer of our own
	// and blitted upside down (its row 0 is the image's top row).
	GLuint readFramebuffer = 0;
	glGenFramebuffers(1, &readFramebuffer);
	glBindFramebuffer(GL_READ_FRAMEBUFFER, readFramebuffer);
	glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D,
	                       onCpu ? cpuTexture : (*renderer)->outputTexture(), 0);
	glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);

	effects::RenderOptions render;
	render.feather = !args.noFeather;
	using Clock = std::chrono::steady_clock;
	auto windowStart = Clock::now();
	int windowFrames = 0, frame = 0;
	double fps = 0.0;
	int status = 0;
	while (!glfwWindowShouldClose(window)) {
		if (args.sweep > 0) {
			if (frame >= args.sweep)
				break;
			state.position = state.maxPosition * frame / std::max(args.sweep - 1, 1);
		}
		const std::vector<float> weights = weightsAt(state.position, n);
		if (onCpu) {
			auto frameOut = effects::interpolateImages(input, weights, render);
			if (!frameOut) {
				status = app::fail(frameOut.error());
				break;
			}
			cpuFrame = *frameOut;
			glBindTexture(GL_TEXTURE_2D, cpuTexture);
			glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
			glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, size.width, size.height, GL_BGR,
			                GL_UNSIGNED_BYTE, cpuFrame.data);
		} else if (auto ok = (*renderer)->draw(weights, render); !ok) {
			status = app::fail(ok.error());
			break;
		}
		int fbWidth = 0, fbHeight = 0;
		glfwGetFramebufferSize(window, &fbWidth, &fbHeight);
		state.width = std::max(1, windowWidth);
		glBindFramebuffer(GL_READ_FRAMEBUFFER, readFramebuffer);
		glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
		glViewport(0, 0, fbWidth, fbHeight);
		glBlitFramebuffer(0, 0, size.width, size.height, 0, fbHeight, fbWidth, 0,
		                  GL_COLOR_BUFFER_BIT, GL_LINEAR);
		glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
		glfwSwapBuffers(window);
		glfwPollEvents();
		++frame;
		++windowFrames;
		const double elapsed =
		        std::chrono::duration<double>(Clock::now() - windowStart).count();
		if (elapsed >= 0.5) {
			fps = windowFrames / elapsed;
			windowFrames = 0;
			windowStart = Clock::now();
			char title[160];
			std::snprintf(title, sizeof(title),
			              "timeslice-view - position %.2f - %.1f fps", state.position,
			              fps);
			glfwSetWindowTitle(window, title);
			if (args.sweep > 0 && !args.solve.quiet)
				std::fprintf(stderr, "view: %.1f fps\n", fps);
		}
	}
	if (status == 0 && !args.screenshot.empty()) {
		auto image = onCpu ? core::Result<cv::Mat>(cpuFrame) : (*renderer)->readback();
		if (!image)
			status = app::fail(image.error());
		else if (auto ok = core::writeImage(args.screenshot, *image); !ok)
			status = app::fail(ok.error());
	}
	if (status == 0 && args.sweep > 0)
		std::fprintf(stderr, "view: %d frames drawn\n", frame);
	glDeleteFramebuffers(1, &readFramebuffer);
	if (cpuTexture)
		glDeleteTextures(1, &cpuTexture);
	renderer->reset(); // GL objects go while the window's context is current
	glfwDestroyWindow(window);
	return status;
}

} // namespace

int main(int argc, char **argv)
{
	CLI::App cli {
		"timeslice-view: real-time interpolation between 2 to 4 images on a line.\n"
		"Drag with the left mouse button (or press Left / Right) to move between "
		"the images; Esc or Q quits. The title shows the frame rate.\n\n"
		"Examples:\n"
		"  timeslice-view a.png b.png\n"
		"  timeslice-view view1.png view2.png view3.png --preset flow\n"
		"  xvfb-run -a timeslice-view a.png b.png --sweep 60 --screenshot last.png"
	};
	ViewArgs args;
	cli.add_option("images", args.images, "2 to 4 images of one size, in rig order")
	        ->required()
	        ->expected(2, 4)
	        ->check(CLI::ExistingFile);
	cli.add_option("--position", args.position, "Start position: 0 = first image, N-1 = last")
	        ->capture_default_str();
	cli.add_option("--sweep", args.sweep,
	               "Draw this many frames sweeping from the first image to the last, then "
	               "quit (for scripts and tests)")
	        ->check(CLI::Range(1, 100000));
	cli.add_option("--screenshot", args.screenshot, "On exit, write the last frame here");
	cli.add_flag("--no-feather", args.noFeather, "Disable feathering at discontinuities");
	cli.add_option("--renderer", args.renderer,
	               "auto (GL on a GPU, the CPU reference where GL is software: it is faster "
	               "there), gl or cpu")
	        ->check(CLI::IsMember({ "auto", "gl", "cpu" }))
	        ->capture_default_str();
	cli.add_option("--mesh-tolerance", args.meshTolerance,
	               "Mesh simplification in pixels (0 = full per-pixel mesh)")
	        ->check(CLI::Range(0.0, 1.0))
	        ->capture_default_str();
	app::addSolveOptions(cli, args.solve);
	CLI11_PARSE(cli, argc, argv);
	return run(args);
}
