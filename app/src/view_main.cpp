// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-view A B [C D]: a real-time viewer of the interpolation between
// 2 to 4 images along a line (views of a rig, or frames of a take). The
// fields between neighbours are solved at start; dragging the mouse (or the
// arrow keys) moves the position, and the window title shows the frame rate.
//
// timeslice-view TAKE: scrubs a take's lattice, the place s along the rig
// with horizontal drags and the time t with vertical ones. The fields of the
// triangle under the cursor are loaded (or solved into the take's cache) by
// a worker thread; until they are there the nearest recorded frame is
// shown, so the window never waits for a solve.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>
#include <GL/glcorearb.h>
#include <GLFW/glfw3.h>
#include <opencv2/imgproc.hpp>

#include "cli_common.h"
#include "take_lattice.h"
#include "timeslice/core/image_io.h"
#include "timeslice/effects/gl_renderer.h"
#include "timeslice/effects/interpolation.h"
#include "timeslice/effects/lattice_view.h"

using namespace timeslice;

namespace {

struct ViewArgs {
	std::vector<std::filesystem::path> images; ///< Or one take folder.
	std::vector<std::string> exclude;
	std::optional<double> time; ///< Take mode: the start time (and --sweep's).
	bool noSolve = false;
	bool positionGiven = false;
	effects::RenderOptions render;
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
	double position = 0.0; ///< In [0, N - 1]: image k at k; s in take mode.
	double minPosition = 0.0;
	double maxPosition = 1.0;
	bool dragging = false;
	double dragX = 0.0, dragY = 0.0, dragPosition = 0.0, dragTime = 0.0;
	int width = 1;
	int height = 1;
	/// Take mode: the time t on the common clock, within [minTime, maxTime].
	double time = 0.0, minTime = 0.0, maxTime = 0.0;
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
	glfwGetCursorPos(window, &state->dragX, &state->dragY);
	state->dragPosition = state->position;
	state->dragTime = state->time;
}

void onCursor(GLFWwindow *window, double x, double y)
{
	ViewState *state = stateOf(window);
	if (!state->dragging)
		return;
	// A drag across the whole window moves from the first to the last image
	// (camera); one down its height from the first to the last time.
	const double span = state->maxPosition - state->minPosition;
	const double moved = (x - state->dragX) / std::max(state->width, 1) * span;
	state->position =
	        std::clamp(state->dragPosition + moved, state->minPosition, state->maxPosition);
	const double down =
	        (y - state->dragY) / std::max(state->height, 1) * (state->maxTime - state->minTime);
	state->time = std::clamp(state->dragTime + down, state->minTime, state->maxTime);
}

void onKey(GLFWwindow *window, int key, int, int action, int)
{
	ViewState *state = stateOf(window);
	if (action == GLFW_RELEASE)
		return;
	if (key == GLFW_KEY_ESCAPE || key == GLFW_KEY_Q)
		glfwSetWindowShouldClose(window, GLFW_TRUE);
	const double step = 0.02 * (state->maxPosition - state->minPosition);
	if (key == GLFW_KEY_LEFT)
		state->position = std::max(state->minPosition, state->position - step);
	if (key == GLFW_KEY_RIGHT)
		state->position = std::min(state->maxPosition, state->position + step);
	const double timeStep = 0.02 * (state->maxTime - state->minTime);
	if (key == GLFW_KEY_UP)
		state->time = std::max(state->minTime, state->time - timeStep);
	if (key == GLFW_KEY_DOWN)
		state->time = std::min(state->maxTime, state->time + timeStep);
}

/// Take mode: loads (or solves) the input of the lattice sample the view
/// wants on a thread of its own, so that the window never waits for it.
class SampleLoader
{
public:
	SampleLoader(const core::LatticeFields &fields, bool solveMissing)
	    : fields_(fields), solveMissing_(solveMissing), thread_([this] { work(); })
	{}

	~SampleLoader()
	{
		{
			const std::lock_guard lock(mutex_);
			stop_ = true;
		}
		wake_.notify_all();
		thread_.join();
	}

	/// Asks for \p sample's input (replacing an older wish not yet begun).
	void request(const core::LatticeSample &sample)
	{
		{
			const std::lock_guard lock(mutex_);
			if (wanted_ && wanted_->nodes == sample.nodes)
				return;
			if (busyNodes_ == sample.nodes)
				return;
			wanted_ = sample;
		}
		wake_.notify_all();
	}

	/// The input of \p nodes if it is ready (the error if it failed).
	std::optional<core::Result<effects::BlendInput>> take(const std::vector<std::size_t> &nodes,
	                                                      bool wait)
	{
		std::unique_lock lock(mutex_);
		if (wait)
			done_.wait(lock, [&] { return readyNodes_ == nodes && ready_; });
		if (readyNodes_ != nodes || !ready_)
			return std::nullopt;
		auto out = std::move(ready_);
		ready_.reset();
		readyNodes_.clear();
		return out;
	}

private:
	void work()
	{
		std::unique_lock lock(mutex_);
		while (true) {
			wake_.wait(lock, [&] { return stop_ || wanted_; });
			if (stop_)
				return;
			const core::LatticeSample sample = *wanted_;
			wanted_.reset();
			busyNodes_ = sample.nodes;
			lock.unlock();
			auto input = effects::sampleInput(fields_, sample, solveMissing_);
			lock.lock();
			busyNodes_.clear();
			ready_ = std::move(input);
			readyNodes_ = sample.nodes;
			done_.notify_all();
		}
	}

	const core::LatticeFields &fields_;
	bool solveMissing_;
	std::mutex mutex_;
	std::condition_variable wake_, done_;
	std::optional<core::LatticeSample> wanted_;
	std::vector<std::size_t> busyNodes_, readyNodes_;
	std::optional<core::Result<effects::BlendInput>> ready_;
	bool stop_ = false;
	std::thread thread_; ///< Last: it starts once the rest is built.
};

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

/// What the window shows next: the renderer's input drawn at \p weights
/// (GL), or a host image (the CPU reference's output, or a recorded frame).
struct ViewFrame {
	std::vector<float> weights;
	cv::Mat host;
};

/// Makes each frame of the window: sets the renderer's input where it
/// changes, and fills \p frame. \p gl is false when the CPU renders.
using FrameSource = std::function<core::Result<void>(
        ViewState &state, effects::GlRenderer &renderer, bool gl, ViewFrame &frame)>;

/// Opens the window and runs its loop until it closes (or --sweep ends).
/// \p sweep moves the state for frame i of n; \p title names the place.
int runWindow(const ViewArgs &args, cv::Size size, ViewState &state, const FrameSource &next,
              const std::function<void(ViewState &, int, int)> &sweep,
              const std::function<std::string(const ViewState &)> &title)
{
	GlfwSession glfw;
	if (!glfw.ok)
		return app::fail("cannot start GLFW (is there a display? use xvfb-run for none): " +
		                 glfwError());
	glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
	glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
	glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
	glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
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
	GLuint hostTexture = 0;
	glGenTextures(1, &hostTexture);
	glBindTexture(GL_TEXTURE_2D, hostTexture);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
	glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, size.width, size.height, 0, GL_BGR,
	             GL_UNSIGNED_BYTE, nullptr);
	if (onCpu && args.renderer == "auto")
		std::fprintf(stderr,
		             "view: GL is software here (%s): the CPU reference renderer is "
		             "faster, using it (--renderer gl forces GL)\n",
		             rendererName.c_str());
	std::fprintf(stderr, "view: %s; %dx%d\n",
	             onCpu ? "CPU reference renderer" : (*renderer)->description().c_str(),
	             size.width, size.height);

	glfwSetWindowUserPointer(window, &state);
	glfwSetMouseButtonCallback(window, onMouseButton);
	glfwSetCursorPosCallback(window, onCursor);
	glfwSetKeyCallback(window, onKey);

	// The shown texture, read through a framebuffer of our own and blitted
	// upside down (its row 0 is the image's top row).
	GLuint readFramebuffer = 0;
	glGenFramebuffers(1, &readFramebuffer);

	using Clock = std::chrono::steady_clock;
	auto windowStart = Clock::now();
	int windowFrames = 0, frame = 0;
	double fps = 0.0;
	int status = 0;
	cv::Mat lastHost;
	bool lastWasHost = false;
	while (!glfwWindowShouldClose(window)) {
		if (args.sweep > 0) {
			if (frame >= args.sweep)
				break;
			sweep(state, frame, args.sweep);
		}
		ViewFrame shown;
		if (auto ok = next(state, **renderer, !onCpu, shown); !ok) {
			status = app::fail(ok.error());
			break;
		}
		GLuint texture = hostTexture;
		if (!shown.host.empty()) {
			lastHost = shown.host;
			glBindTexture(GL_TEXTURE_2D, hostTexture);
			glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
			glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, size.width, size.height, GL_BGR,
			                GL_UNSIGNED_BYTE, lastHost.data);
		} else if (auto ok = (*renderer)->draw(shown.weights, args.render); !ok) {
			status = app::fail(ok.error());
			break;
		} else {
			texture = (*renderer)->outputTexture();
		}
		lastWasHost = !shown.host.empty();
		int fbWidth = 0, fbHeight = 0;
		glfwGetFramebufferSize(window, &fbWidth, &fbHeight);
		state.width = windowWidth;
		state.height = windowHeight;
		glBindFramebuffer(GL_READ_FRAMEBUFFER, readFramebuffer);
		glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D,
		                       texture, 0);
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
			char rate[48];
			std::snprintf(rate, sizeof(rate), " - %.1f fps", fps);
			glfwSetWindowTitle(window,
			                   ("timeslice-view - " + title(state) + rate).c_str());
			if (args.sweep > 0 && !args.solve.quiet)
				std::fprintf(stderr, "view: %.1f fps\n", fps);
		}
	}
	if (status == 0 && !args.screenshot.empty()) {
		auto image =
		        lastWasHost ? core::Result<cv::Mat>(lastHost) : (*renderer)->readback();
		if (!image)
			status = app::fail(image.error());
		else if (auto ok = core::writeImage(args.screenshot, *image); !ok)
			status = app::fail(ok.error());
	}
	if (status == 0 && args.sweep > 0)
		std::fprintf(stderr, "view: %d frames drawn\n", frame);
	glDeleteFramebuffers(1, &readFramebuffer);
	glDeleteTextures(1, &hostTexture);
	renderer->reset(); // GL objects go while the window's context is current
	glfwDestroyWindow(window);
	return status;
}

/// 2 to 4 images on a line, the fields between neighbours solved at start.
int runImages(const ViewArgs &args)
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

	ViewState state;
	state.maxPosition = double(n - 1);
	state.position = std::clamp(args.position, 0.0, state.maxPosition);
	bool uploaded = false;
	const FrameSource next = [&](ViewState &st, effects::GlRenderer &renderer, bool gl,
	                             ViewFrame &frame) -> core::Result<void> {
		frame.weights = weightsAt(st.position, n);
		if (!gl) {
			auto out = effects::interpolateImages(input, frame.weights, args.render);
			if (!out)
				return std::unexpected(out.error());
			frame.host = *out;
			return {};
		}
		if (!uploaded) {
			if (auto ok = renderer.setInput(input); !ok)
				return ok;
			uploaded = true;
			std::fprintf(stderr, "view: %zu images, upload %.0f ms\n", n,
			             renderer.timings().uploadMs);
		}
		return {};
	};
	return runWindow(
	        args, input.images.front().size(), state, next,
	        [](ViewState &st, int i, int count) {
		        st.position = st.maxPosition * i / std::max(count - 1, 1);
	        },
	        [](const ViewState &st) {
		        char text[64];
		        std::snprintf(text, sizeof(text), "position %.2f", st.position);
		        return std::string(text);
	        });
}

/// A take's lattice, scrubbed in s and t.
int runTake(const ViewArgs &args)
{
	app::LatticeArgs la;
	la.take = args.images.front();
	la.exclude = args.exclude;
	la.preset = args.solve.preset;
	la.opt = args.solve.set;
	auto tl = app::openTakeLattice(la);
	if (!tl)
		return app::fail(tl.error());
	const core::Lattice &lattice = *(*tl)->lattice;
	const core::LatticeFields &fields = *(*tl)->fields;
	if (lattice.dimensions() != 1)
		return app::fail(la.take.string() +
		                 ": timeslice-view scrubs lines and arcs of cameras; this take's "
		                 "cameras form a 2-D array");
	ViewState state;
	std::tie(state.minPosition, state.maxPosition) = lattice.sRange();
	std::tie(state.minTime, state.maxTime) = lattice.commonTimeRange();
	state.position = std::clamp(
	        args.positionGiven ? args.position : 0.5 * (state.minPosition + state.maxPosition),
	        state.minPosition, state.maxPosition);
	state.time = std::clamp(args.time.value_or(0.5 * (state.minTime + state.maxTime)),
	                        state.minTime, state.maxTime);
	auto first = fields.image(0);
	if (!first)
		return app::fail(first.error());
	std::fprintf(stderr,
	             "view: take %s, %zu cameras, s %.3g to %.3g, t %.3f to %.3f s; drag "
	             "sideways for s, up and down for t\n",
	             la.take.c_str(), lattice.cameras().size(), state.minPosition,
	             state.maxPosition, state.minTime, state.maxTime);

	SampleLoader loader(fields, !args.noSolve);
	std::vector<std::size_t> current; // The nodes of the renderer's input.
	effects::BlendInput cpuInput;
	std::string problem; // The last loading error, reported once.
	bool waiting = false;
	const FrameSource next = [&](ViewState &st, effects::GlRenderer &renderer, bool gl,
	                             ViewFrame &frame) -> core::Result<void> {
		auto sample = lattice.locate(st.position, st.time);
		if (!sample)
			return std::unexpected(sample.error());
		waiting = false;
		if (sample->nodes.size() == 1) {
			auto image = fields.image(sample->nodes.front());
			if (!image)
				return std::unexpected(image.error());
			frame.host = *image;
			return {};
		}
		if (sample->nodes != current) {
			loader.request(*sample);
			auto input = loader.take(sample->nodes, args.sweep > 0);
			if (input && !*input && args.sweep > 0)
				return std::unexpected(input->error());
			if (input && *input) {
				if (gl) {
					if (auto ok = renderer.setInput(**input); !ok)
						return ok;
				} else {
					cpuInput = std::move(**input);
				}
				current = sample->nodes;
			} else {
				if (input && !*input && input->error().message != problem) {
					problem = input->error().message;
					std::fprintf(stderr, "view: %s\n", problem.c_str());
				}
				// Meanwhile the nearest recorded frame.
				auto image =
				        fields.image(lattice.nearestNode(st.position, st.time));
				if (!image)
					return std::unexpected(image.error());
				frame.host = *image;
				waiting = true;
				return {};
			}
		}
		frame.weights = sample->weights;
		if (!gl) {
			auto out = effects::interpolateImages(cpuInput, frame.weights, args.render);
			if (!out)
				return std::unexpected(out.error());
			frame.host = *out;
		}
		return {};
	};
	return runWindow(
	        args, first->size(), state, next,
	        [](ViewState &st, int i, int count) {
		        st.position = st.minPosition + (st.maxPosition - st.minPosition) * i /
		                                               std::max(count - 1, 1);
	        },
	        [&](const ViewState &st) {
		        char text[96];
		        std::snprintf(text, sizeof(text), "s %.3f, t %.3f s%s", st.position,
		                      st.time, waiting ? " (fields loading: nearest frame)" : "");
		        return std::string(text);
	        });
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
		"  xvfb-run -a timeslice-view a.png b.png --sweep 60 --screenshot last.png\n\n"
		"timeslice-view TAKE scrubs a take's camera/time lattice instead: drag sideways "
		"(or Left / Right) to move along the rig, up and down (or Up / Down) to move in "
		"time. The fields under the cursor are read from the take's cache, or solved "
		"into it by a worker (the nearest recorded frame shows meanwhile).\n"
		"  timeslice-view takes/t1 --preset flow\n"
		"  xvfb-run -a timeslice-view takes/t1 --time 0.4 --sweep 30 --screenshot s.png"
	};
	ViewArgs args;
	cli.add_option("inputs", args.images,
	               "2 to 4 images of one size, in rig order; or one take folder")
	        ->required()
	        ->expected(1, 4)
	        ->check(CLI::ExistingPath);
	auto *position = cli.add_option("--position", args.position,
	                                "Start position: 0 = first image, N-1 = last; for a "
	                                "take the place s (default: the middle)")
	                         ->capture_default_str();
	cli.add_option("--time", args.time,
	               "Take: the time on the common clock, seconds (default: the middle)");
	cli.add_option("--exclude", args.exclude, "Take: leave camera CAM out (repeatable)");
	cli.add_flag("--no-solve", args.noSolve,
	             "Take: show the nearest frame where a field is not in the cache, "
	             "instead of solving it");
	cli.add_option("--sweep", args.sweep,
	               "Draw this many frames sweeping from the first image (camera) to the "
	               "last, then quit (for scripts and tests; a take's fields are waited for)")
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
	args.positionGiven = position->count() > 0;
	args.render.feather = !args.noFeather;
	if (args.images.size() == 1) {
		if (!std::filesystem::is_directory(args.images.front()))
			return app::fail(args.images.front().string() +
			                 ": give a take folder, or 2 to 4 images");
		return runTake(args);
	}
	for (const auto &image : args.images)
		if (!std::filesystem::is_regular_file(image))
			return app::fail(image.string() + ": not an image file");
	return runImages(args);
}
