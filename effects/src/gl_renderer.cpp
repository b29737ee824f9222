// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/gl_renderer.h"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <new>
#include <optional>
#include <string>
#include <utility>

#include <GL/glcorearb.h>
#include <opencv2/imgproc.hpp>

#include "gl_mesh.h"
#include "gl_objects.h"
#include "shader_sources.h"
#include "timeslice/core/divergence.h"

/*
 * GPU implementation of the rules at the top of cpu_renderer.cpp. Each
 * field is uploaded as (u, v, div, confidence) texels: the divergence is
 * linear in the field, so a layer's div(D) for D = sum_k s_k f_k is the same
 * sum, and the connectedness needs no pass of its own.
 *
 *   1. Per drawn layer (weight > 0), mesh.vert + mesh.frag: the layer's
 *      triangle list (gl_mesh.cpp) over the padded vertex grid. The vertex
 *      shader computes each vertex's motion, connectedness and depth |D|
 *      (faster in front: a GL_GREATER test on a float depth buffer cleared to
 *      0); the rasteriser interpolates them linearly (noperspective), as the
 *      CPU does; the fragment shader samples the image and writes the
 *      winning colour and connectedness (RGBA16, colour / 255: 1/257 of a
 *      grey level apart at most) and its warped motion (RG32F) into the
 *      layer's own targets.
 *   2. compose.frag reads every layer at once: sum w c I over sum w c, the
 *      fall-back to the un-warped blend, and the feathering marks; it writes
 *      the 8-bit result, or with feathering the colour and mark (RGBA16), and
 *   3. feather.frag low-passes the pixels near a mark and rounds into the
 *      RGBA8 output.
 *
 * Two-channel and 16-bit targets, and one pass reading all layers instead of
 * one blended pass per layer, keep the bytes per pixel low: software GL
 * (llvmpipe) spends three times as long on an RGBA32F target as on an RG32F
 * or RGBA16 one, and as long on four fetches from an RGBA8 texture as on one
 * from the 3-byte integer format. Images are GL_RGBA8 textures filtered by
 * hand on their integer values, so colours are the same floats as on the
 * CPU. NaN never reaches the GPU: pairInput() turns it into zero motion with
 * zero confidence first, which is what the CPU reference does with it, and
 * BlendInput::check() and renderLayers() reject it.
 */

namespace timeslice::effects {

using namespace gl_detail;

namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start)
{
	return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::unexpected<core::Error> invalid(std::string message)
{
	return core::makeError(core::ErrorCode::InvalidArgument, std::move(message));
}

} // namespace

core::Validation GlRendererOptions::validate() const
{
	core::Validation v;
	if (!(meshTolerance >= 0.0f && meshTolerance <= 1.0f)) {
		v.validity = core::Validity::Invalid;
		v.message += "meshTolerance must be in [0, 1] pixels; ";
	}
	if (blockSize < 2 || blockSize > 64 || blockSize % 2 != 0) {
		v.validity = core::Validity::Invalid;
		v.message += "blockSize must be even and in [2, 64]; ";
	}
	bool powerOfTwo = blockSize > 0 && maxBlockSize >= blockSize && maxBlockSize <= 256 &&
	                  maxBlockSize % blockSize == 0;
	for (int ratio = powerOfTwo ? maxBlockSize / blockSize : 0; ratio > 1; ratio /= 2)
		powerOfTwo = powerOfTwo && ratio % 2 == 0;
	if (!powerOfTwo) {
		v.validity = core::Validity::Invalid;
		v.message += "maxBlockSize must be blockSize times a power of two, at most 256; ";
	}
	return v;
}

struct GlRenderer::Impl {
	GlRendererOptions options;
	std::string description;
	GlTimings timings;
	// Depth in [0, 1] without the [-1, 1] round trip keeps small motion
	// differences apart; GL 4.5 has glClipControl.
	bool clipControl = false;

	Program mesh, feather;
	/// compose.frag for 1 to 4 drawn layers, without and with feathering:
	/// composePrograms[2 * (layers - 1) + feather].
	std::array<Program, 8> composePrograms;
	VertexArray vertexArray;

	// Input, kept on the host too: the field textures carry each field's
	// divergence at the connectedness radius, rebuilt when a draw asks for
	// another radius. In layer mode (renderLayers) image i's only motion term
	// is its own displacement, stored at fields[i][i] with scale 1.
	cv::Size size;
	std::size_t count = 0;
	bool layerMode = false;
	std::vector<std::vector<cv::Mat>> hostFields;
	std::vector<cv::Mat> hostConfidence;
	int packedRadius = 0;
	std::array<InputTexture, 4> images;
	std::array<std::array<InputTexture, 4>, 4> fields;
	std::array<InputTexture, 4> confidence;
	// Host memory kept from one input to the next, as the textures are:
	// packField()'s output per field (as fields), per image without any
	// field, and a confidence of 1.
	std::array<std::array<cv::Mat, 4>, 4> packedFields;
	std::array<cv::Mat, 4> packedStill;
	cv::Mat ones;
	// The index lists are built in one kept host vector.
	std::array<IndexBuffer, 4> meshes;
	std::vector<uint32_t> meshScratch;

	// Render targets, sized to the input: one colour and warped-motion pair
	// per layer (created for the first count), the blend before feathering
	// and the output.
	std::array<Texture, 4> layerColour, layerWarped;
	std::array<Framebuffer, 4> layerTarget;
	std::size_t layerTargets = 0;
	Texture composed, output;
	Renderbuffer depth;
	Framebuffer composedTarget, outputTarget;
	bool drawn = false;

	/// Replaces the input; on any failure (a GL error, or an exception,
	/// which it rethrows) the renderer is left with no input at all rather
	/// than half of one.
	core::Result<void> upload(const std::vector<cv::Mat> &imageList,
	                          const std::vector<std::vector<cv::Mat>> &fieldMatrix,
	                          const std::vector<cv::Mat> &confidenceList, bool layers);
	core::Result<void> replaceInput(const std::vector<cv::Mat> &imageList,
	                                const std::vector<std::vector<cv::Mat>> &fieldMatrix,
	                                const std::vector<cv::Mat> &confidenceList, bool layers);
	void packFields(int radius);
	/// Frees image slot i: its textures, host buffers and index buffer.
	void dropImage(std::size_t i);
	/// No input: every slot freed.
	void dropInput();
	void allocateTargets();
	void allocateLayerTargets(std::size_t layers);
	core::Result<void> drawTerms(std::span<const float> weights, const RenderOptions &options);
};

GlRenderer::GlRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{}

GlRenderer::~GlRenderer() = default;

core::Result<std::unique_ptr<GlRenderer>> GlRenderer::create(const GlRendererOptions &options)
{
	if (const core::Validation v = options.validate(); !v.ok())
		return invalid("GL renderer options: " + v.message);
	const auto *version = reinterpret_cast<const char *>(glGetString(GL_VERSION));
	if (!version)
		return core::makeError(core::ErrorCode::Unsupported,
		                       "GL renderer: no current OpenGL context");
	GLint major = 0, minor = 0;
	glGetIntegerv(GL_MAJOR_VERSION, &major);
	glGetIntegerv(GL_MINOR_VERSION, &minor);
	const auto *rendererName = reinterpret_cast<const char *>(glGetString(GL_RENDERER));
	const std::string description =
	        std::string(rendererName ? rendererName : "unknown renderer") + ", " + version;
	if (major * 10 + minor < 33)
		return core::makeError(
		        core::ErrorCode::Unsupported,
		        "GL renderer: needs OpenGL 3.3 core or later, the context is " +
		                description);

	auto impl = std::make_unique<Impl>();
	impl->options = options;
	impl->description = description;
	impl->clipControl = major * 10 + minor >= 45;
	struct Pass {
		Program *program;
		const char *vertex, *fragment;
	};
	const Pass passes[] = {
		{ &impl->mesh, "mesh.vert", "mesh.frag" },
		{ &impl->feather, "fullscreen.vert", "feather.frag" },
	};
	for (const Pass &pass : passes) {
		auto program = linkProgram(pass.vertex, pass.fragment);
		if (!program)
			return std::unexpected(program.error());
		*pass.program = std::move(*program);
	}
	for (std::size_t k = 0; k < impl->composePrograms.size(); ++k) {
		const std::string defines = "#define LAYERS " + std::to_string(k / 2 + 1) + "\n" +
		                            (k % 2 ? "#define FEATHER 1\n" : "");
		const std::string derivatives =
		        options.quadDerivatives ? "#define QUAD_DERIVATIVES 1\n" : "";
		auto program =
		        linkProgram("fullscreen.vert", "compose.frag", defines + derivatives);
		// GL_ARB_derivative_control asks for GLSL 4.00; a driver that
		// refuses it in a 3.30 shader gets the fetches (the same marks).
		if (!program && options.quadDerivatives)
			program = linkProgram("fullscreen.vert", "compose.frag", defines);
		if (!program)
			return std::unexpected(program.error());
		impl->composePrograms[k] = std::move(*program);
	}
	// Texture units never change: set once per program. Samplers a compose
	// program with fewer layers lacks have location -1, which glUniform
	// ignores.
	auto units = [](const Program &program,
	                std::initializer_list<std::pair<const char *, GLint>> samplers) {
		glUseProgram(program.get());
		for (const auto &[name, unit] : samplers)
			glUniform1i(glGetUniformLocation(program.get(), name), unit);
	};
	units(impl->mesh, { { "field0", 0 },
	                    { "field1", 1 },
	                    { "field2", 2 },
	                    { "confidence", 3 },
	                    { "image", 4 } });
	units(impl->feather, { { "colour", 0 } });
	for (const Program &compose : impl->composePrograms)
		units(compose, { { "colour0", 0 },
		                 { "colour1", 1 },
		                 { "colour2", 2 },
		                 { "colour3", 3 },
		                 { "warped0", 4 },
		                 { "warped1", 5 },
		                 { "warped2", 6 },
		                 { "warped3", 7 },
		                 { "image0", 8 },
		                 { "image1", 9 },
		                 { "image2", 10 },
		                 { "image3", 11 } });
	glUseProgram(0);
	GLuint vao = 0;
	glGenVertexArrays(1, &vao);
	impl->vertexArray = VertexArray(vao);
	if (auto failure = glFailure("set-up"))
		return std::unexpected(*failure);
	return std::unique_ptr<GlRenderer>(new GlRenderer(std::move(impl)));
}

void GlRenderer::Impl::dropImage(std::size_t i)
{
	images[i].reset();
	confidence[i].reset();
	for (std::size_t j = 0; j < 4; ++j) {
		fields[i][j].reset();
		packedFields[i][j].release();
	}
	packedStill[i].release();
	meshes[i].reset();
}

void GlRenderer::Impl::dropInput()
{
	count = 0;
	for (std::size_t i = 0; i < 4; ++i)
		dropImage(i);
}

void GlRenderer::Impl::allocateTargets()
{
	// Linear: feather.frag ORs the 3x3 marks (alpha) in 4 samples.
	composed = makeTexture(GL_RGBA16, size, GL_RGBA, GL_UNSIGNED_SHORT, nullptr, GL_LINEAR);
	output = makeTexture(GL_RGBA8, size, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
	GLuint rb = 0;
	glGenRenderbuffers(1, &rb);
	glBindRenderbuffer(GL_RENDERBUFFER, rb);
	glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, size.width, size.height);
	depth = Renderbuffer(rb);
	composedTarget = makeFramebuffer({ composed.get() });
	outputTarget = makeFramebuffer({ output.get() });
	for (std::size_t i = 0; i < layerTargets; ++i) {
		layerTarget[i].reset();
		layerColour[i].reset();
		layerWarped[i].reset();
	}
	layerTargets = 0;
	glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

void GlRenderer::Impl::allocateLayerTargets(std::size_t layers)
{
	for (; layerTargets < layers; ++layerTargets) {
		const std::size_t i = layerTargets;
		layerColour[i] = makeTexture(GL_RGBA16, size, GL_RGBA, GL_UNSIGNED_SHORT, nullptr);
		layerWarped[i] = makeTexture(GL_RG32F, size, GL_RG, GL_FLOAT, nullptr);
		layerTarget[i] = makeFramebuffer({ layerColour[i].get(), layerWarped[i].get() },
		                                 depth.get());
	}
	glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

namespace {

/// (u, v, div, confidence) per pixel into \p packed (CV_32FC4 of \p size,
/// its memory reused when it has that already): the field, its divergence
/// at +-radius (core::divergenceAt(), as cpu_renderer.cpp), and the confidence of the image it
/// starts from (empty = 1). An empty field is no motion.
void packField(const cv::Mat &field, const cv::Mat &confidence, int radius, cv::Size size,
               cv::Mat &packed)
{
	const int width = size.width, height = size.height;
	packed.create(size, CV_32FC4);
	cv::parallel_for_(cv::Range(0, height), [&](const cv::Range &range) {
		for (int y = range.start; y < range.end; ++y) {
			const float *conf = confidence.empty() ? nullptr : confidence.ptr<float>(y);
			auto *out = packed.ptr<cv::Vec4f>(y);
			if (field.empty()) {
				for (int x = 0; x < width; ++x)
					out[x] = cv::Vec4f(0.0f, 0.0f, 0.0f, conf ? conf[x] : 1.0f);
				continue;
			}
			const auto *row = field.ptr<cv::Vec2f>(y);
			for (int x = 0; x < width; ++x)
				out[x] = cv::Vec4f(row[x][0], row[x][1],
				                   core::divergenceAt(field, x, y, radius),
				                   conf ? conf[x] : 1.0f);
		}
	});
}

} // namespace

void GlRenderer::Impl::packFields(int radius)
{
	const auto start = Clock::now();
	// The vertex shader interpolates u, v (pixels) and the connectedness
	// (a weight in [0, 1], from the divergence: bounded by meshIndices() in
	// those terms), each within its bound of the per-pixel mesh's at every
	// vertex; the confidence must match exactly.
	const float tolerance = options.meshTolerance;
	const cv::Vec4f bounds(tolerance, tolerance, tolerance / 16.0f, 0.0f);
	const cv::Mat noConfidence;
	for (std::size_t i = 0; i < count; ++i) {
		const cv::Mat &conf = hostConfidence.empty() ? noConfidence : hostConfidence[i];
		std::vector<cv::Mat> packed;
		for (std::size_t j = 0; j < fields[i].size(); ++j) {
			// Slots of fields this input does not have are freed.
			if (j >= count || hostFields[i][j].empty() || (i == j) != layerMode) {
				fields[i][j].reset();
				packedFields[i][j].release();
				continue;
			}
			packField(hostFields[i][j], conf, radius, size, packedFields[i][j]);
			packed.push_back(packedFields[i][j]);
			fields[i][j].upload(packed.back(), GL_RGBA32F, GL_RGBA, GL_FLOAT);
		}
		// No field: the image shows as it is, weighted by its confidence.
		if (packed.empty()) {
			packField(cv::Mat(), conf, radius, size, packedStill[i]);
			packed.push_back(packedStill[i]);
		} else {
			packedStill[i].release();
		}
		meshIndices(size.width, size.height, packed, bounds, options.blockSize,
		            options.maxBlockSize, meshScratch);
		glBindVertexArray(vertexArray.get());
		meshes[i].upload(meshScratch);
		glBindVertexArray(0);
	}
	packedRadius = radius;
	timings.meshMs = millisecondsSince(start);
}

core::Result<void> GlRenderer::Impl::upload(const std::vector<cv::Mat> &imageList,
                                            const std::vector<std::vector<cv::Mat>> &fieldMatrix,
                                            const std::vector<cv::Mat> &confidenceList, bool layers)
{
	try {
		return replaceInput(imageList, fieldMatrix, confidenceList, layers);
	} catch (...) {
		dropInput();
		throw;
	}
}

core::Result<void>
GlRenderer::Impl::replaceInput(const std::vector<cv::Mat> &imageList,
                               const std::vector<std::vector<cv::Mat>> &fieldMatrix,
                               const std::vector<cv::Mat> &confidenceList, bool layers)
{
	const auto start = Clock::now();
	drawn = false;
	const cv::Size newSize = imageList.front().size();
	GLint maxSize = 0;
	glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
	if (newSize.width > maxSize || newSize.height > maxSize)
		return invalid("GL renderer: images of " + std::to_string(newSize.width) + "x" +
		               std::to_string(newSize.height) +
		               " exceed this GL's texture limit of " + std::to_string(maxSize) +
		               " pixels per side");
	if (newSize != size || !output.get()) {
		size = newSize;
		allocateTargets();
	}
	count = imageList.size();
	allocateLayerTargets(count);
	layerMode = layers;
	hostFields = fieldMatrix;
	hostConfidence = confidenceList;
	for (std::size_t i = 0; i < 4; ++i) {
		// Slots of images this input does not have are freed; packFields()
		// fills or frees the field slots of the images it has.
		if (i >= count) {
			dropImage(i);
			continue;
		}
		images[i].upload(imageList[i], GL_RGBA8, GL_RGB, GL_UNSIGNED_BYTE);
		const cv::Mat &conf = confidenceList.empty() ? cv::Mat() : confidenceList[i];
		if (conf.empty()) {
			if (ones.size() != size)
				ones = cv::Mat(size, CV_32F, cv::Scalar(1.0));
			confidence[i].upload(ones, GL_R32F, GL_RED, GL_FLOAT);
		} else {
			confidence[i].upload(conf, GL_R32F, GL_RED, GL_FLOAT);
		}
	}
	packFields(RenderOptions {}.connectednessRadius);
	glFinish();
	timings.uploadMs = millisecondsSince(start);
	if (auto failure = glFailure("upload")) {
		// A texture or buffer whose storage failed must not be reused: the
		// next input makes every one anew.
		dropInput();
		return std::unexpected(*failure);
	}
	return {};
}

core::Result<void> GlRenderer::setInput(const BlendInput &input)
{
	try {
		if (auto ok = input.check(); !ok)
			return ok;
		return impl_->upload(input.images, input.fields, input.confidence, false);
	} catch (const cv::Exception &e) {
		return invalid(std::string("GL renderer: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("GL renderer: out of memory");
	}
}

core::Result<void> GlRenderer::Impl::drawTerms(std::span<const float> weights,
                                               const RenderOptions &renderOptions)
{
	if (renderOptions.connectednessRadius != packedRadius)
		packFields(renderOptions.connectednessRadius);
	const int width = size.width, height = size.height;
	glBindVertexArray(vertexArray.get());
	glViewport(0, 0, width, height);
	glDisable(GL_SCISSOR_TEST);
	glDisable(GL_CULL_FACE);
	glDisable(GL_STENCIL_TEST);
	glDisable(GL_BLEND);
	glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
	auto bindTexture = [](GLuint unit, GLuint texture) {
		glActiveTexture(GL_TEXTURE0 + unit);
		glBindTexture(GL_TEXTURE_2D, texture);
	};
	auto uniform = [](const Program &program, const char *name) {
		return glGetUniformLocation(program.get(), name);
	};
	const float clearColour[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
	// compose.frag reads x >= 1e29 as "no triangle covers this pixel".
	const float uncovered[4] = { 1.0e30f, 0.0f, 0.0f, 0.0f };

	// 1. Each drawn layer's warped mesh, faster in front.
	glUseProgram(mesh.get());
	glUniform2i(uniform(mesh, "size"), width, height);
	glUniform1f(uniform(mesh, "minConnectedness"), renderOptions.minConnectedness);
	glUniform1i(uniform(mesh, "zeroToOneDepth"), clipControl ? 1 : 0);
	if (clipControl)
		glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
	glEnable(GL_DEPTH_TEST);
	glDepthFunc(GL_GREATER);
	glDepthMask(GL_TRUE);
	for (std::size_t i = 0; i < count; ++i) {
		if (!(weights[i] > 0.0f))
			continue;
		// The motion terms: D_i = sum_j w_j d_ij, or the layer's own
		// displacement.
		std::array<GLuint, 3> termTextures { 0, 0, 0 };
		std::array<float, 3> scales { 0.0f, 0.0f, 0.0f };
		int terms = 0;
		if (layerMode) {
			termTextures[0] = fields[i][i].get();
			scales[0] = 1.0f;
			terms = 1;
		} else {
			for (std::size_t j = 0; j < count; ++j) {
				if (j == i || !(weights[j] > 0.0f))
					continue;
				termTextures[terms] = fields[i][j].get(); // checked by draw()
				scales[terms] = weights[j];
				++terms;
			}
		}
		glBindFramebuffer(GL_FRAMEBUFFER, layerTarget[i].get());
		glClearBufferfv(GL_COLOR, 0, clearColour);
		glClearBufferfv(GL_COLOR, 1, uncovered);
		const float clearDepth = 0.0f;
		glClearBufferfv(GL_DEPTH, 0, &clearDepth);
		for (GLuint k = 0; k < 3; ++k)
			bindTexture(k, termTextures[k]);
		bindTexture(3, confidence[i].get());
		bindTexture(4, images[i].get());
		glUniform1i(uniform(mesh, "termCount"), terms);
		glUniform3f(uniform(mesh, "scales"), scales[0], scales[1], scales[2]);
		glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, meshes[i].get());
		glDrawElements(GL_TRIANGLES, GLsizei(meshes[i].count()), GL_UNSIGNED_INT, nullptr);
	}
	glDisable(GL_DEPTH_TEST);
	if (clipControl)
		glClipControl(GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE);

	// 2. Blend all layers, fall back, mark; 3. feather and round.
	glBindFramebuffer(GL_FRAMEBUFFER,
	                  renderOptions.feather ? composedTarget.get() : outputTarget.get());
	std::size_t drawnLayers = 0;
	float layerWeights[4] = { 0.0f, 0.0f, 0.0f, 0.0f };
	for (std::size_t i = 0; i < count; ++i) {
		if (!(weights[i] > 0.0f))
			continue;
		const GLuint k = GLuint(drawnLayers);
		bindTexture(k, layerColour[i].get());
		bindTexture(4 + k, layerWarped[i].get());
		bindTexture(8 + k, images[i].get());
		layerWeights[drawnLayers++] = weights[i];
	}
	const Program &compose =
	        composePrograms[2 * (drawnLayers - 1) + (renderOptions.feather ? 1 : 0)];
	glUseProgram(compose.get());
	glUniform4fv(uniform(compose, "weights"), 1, layerWeights);
	glUniform1f(uniform(compose, "threshold2"),
	            renderOptions.featherThreshold * renderOptions.featherThreshold);
	glDrawArrays(GL_TRIANGLES, 0, 3);
	if (renderOptions.feather) {
		glBindFramebuffer(GL_FRAMEBUFFER, outputTarget.get());
		glUseProgram(feather.get());
		bindTexture(0, composed.get());
		glDrawArrays(GL_TRIANGLES, 0, 3);
	}

	glBindFramebuffer(GL_FRAMEBUFFER, 0);
	glBindVertexArray(0);
	glUseProgram(0);
	if (auto failure = glFailure("draw"))
		return std::unexpected(*failure);
	drawn = true;
	return {};
}

core::Result<void> GlRenderer::draw(std::span<const float> weights, const RenderOptions &options)
{
	if (impl_->count == 0)
		return invalid("GL renderer: draw() before setInput()");
	if (const core::Validation v = options.validate(); !v.ok())
		return invalid("render options: " + v.message);
	if (auto ok = checkWeights(weights, impl_->count); !ok)
		return ok;
	// Every field a positive pair of weights needs must be there before any
	// GL state changes.
	for (std::size_t i = 0; i < impl_->count; ++i)
		for (std::size_t j = 0; j < impl_->count; ++j)
			if (!impl_->layerMode && i != j && weights[i] > 0.0f && weights[j] > 0.0f &&
			    !impl_->fields[i][j].get())
				return invalid("GL renderer: field " + std::to_string(i) + "->" +
				               std::to_string(j) +
				               " is needed (both weights are positive) but empty");
	return impl_->drawTerms(weights, options);
}

core::Result<cv::Mat> GlRenderer::readback()
{
	Impl &impl = *impl_;
	if (!impl.drawn)
		return invalid("GL renderer: readback() before draw()");
	try {
		const auto start = Clock::now();
		cv::Mat rgba(impl.size, CV_8UC4);
		glBindFramebuffer(GL_READ_FRAMEBUFFER, impl.outputTarget.get());
		glReadBuffer(GL_COLOR_ATTACHMENT0);
		glPixelStorei(GL_PACK_ALIGNMENT, 4);
		glPixelStorei(GL_PACK_ROW_LENGTH, 0);
		glReadPixels(0, 0, impl.size.width, impl.size.height, GL_RGBA, GL_UNSIGNED_BYTE,
		             rgba.data);
		glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
		if (auto failure = glFailure("readback"))
			return std::unexpected(*failure);
		// The textures hold the images' own channel order (B, G, R).
		cv::Mat out;
		cv::cvtColor(rgba, out, cv::COLOR_BGRA2BGR);
		impl.timings.readbackMs = millisecondsSince(start);
		return out;
	} catch (const cv::Exception &e) {
		return invalid(std::string("GL renderer: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("GL renderer: out of memory");
	}
}

core::Result<cv::Mat> GlRenderer::render(std::span<const float> weights,
                                         const RenderOptions &options)
{
	if (auto ok = draw(weights, options); !ok)
		return std::unexpected(ok.error());
	return readback();
}

core::Result<cv::Mat> GlRenderer::renderLayers(const std::vector<WarpLayer> &layers,
                                               const RenderOptions &options)
{
	try {
		if (layers.size() > 4)
			return invalid("GL renderer: 1 to 4 layers are needed, got " +
			               std::to_string(layers.size()));
		if (const core::Validation v = options.validate(); !v.ok())
			return invalid("render options: " + v.message);
		if (auto ok = checkLayers(layers, "GL renderer"); !ok)
			return std::unexpected(ok.error());
		const std::size_t n = layers.size();
		std::vector<cv::Mat> imageList(n), confidenceList(n);
		std::vector<std::vector<cv::Mat>> fieldMatrix(n, std::vector<cv::Mat>(n));
		std::vector<float> weights(n);
		for (std::size_t i = 0; i < n; ++i) {
			imageList[i] = layers[i].image;
			fieldMatrix[i][i] = layers[i].displacement;
			confidenceList[i] = layers[i].confidence;
			weights[i] = layers[i].weight;
		}
		if (auto ok = impl_->upload(imageList, fieldMatrix, confidenceList, true); !ok)
			return std::unexpected(ok.error());
		if (auto ok = impl_->drawTerms(weights, options); !ok)
			return std::unexpected(ok.error());
		return readback();
	} catch (const cv::Exception &e) {
		return invalid(std::string("GL renderer: OpenCV error: ") + e.what());
	} catch (const std::bad_alloc &) {
		return invalid("GL renderer: out of memory");
	}
}

void GlRenderer::finish()
{
	glFinish();
}

unsigned GlRenderer::outputTexture() const
{
	return impl_->output.get();
}

cv::Size GlRenderer::size() const
{
	return impl_->size;
}

std::size_t GlRenderer::triangleCount(std::size_t i) const
{
	return i < 4 ? impl_->meshes[i].count() / 3 : 0;
}

const GlTimings &GlRenderer::timings() const
{
	return impl_->timings;
}

const std::string &GlRenderer::description() const
{
	return impl_->description;
}

} // namespace timeslice::effects
