// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/effects/cpu_renderer.h"
#include "timeslice/effects/interpolation.h"

namespace timeslice::effects {

/// \brief Options of the GL renderer that the CPU reference does not have.
struct GlRendererOptions {
	/// Mesh simplification, pixels. 0 draws the full per-pixel mesh of the
	/// CPU reference, triangle for triangle. > 0: blocks of blockSize x
	/// blockSize pixels whose fields are affine within this tolerance (the
	/// connectedness they give within tolerance / 16, their confidence
	/// constant) are drawn as a fan of a few triangles, merged in a quadtree
	/// up to maxBlockSize, and strips one pixel wide across straight motion
	/// discontinuities as a few long triangles; the output then moves by at
	/// most about the tolerance. On RubberWhale with the default solver's
	/// fields 0.1 px keeps 13% of the triangles and changes no pixel by more
	/// than 2 grey levels (mean 0.02); on smooth motion a few percent
	/// remain. Software GL (llvmpipe) spends much of its time per triangle;
	/// GPUs gain at 4K.
	float meshTolerance = 0.1f;
	/// Smallest block of the simplification, pixels; even, 2 to 64.
	int blockSize = 2;
	/// Largest block: four affine blocks in a square are merged into one
	/// while the larger one is affine too, up to this size; blockSize times
	/// a power of two, at most 256. Larger triangles cost software GL less.
	int maxBlockSize = 64;
	/// Feathering marks: take each pixel's neighbour inside its 2x2 quad
	/// from the fine derivatives (GL_ARB_derivative_control, core in GL
	/// 4.5) where the driver has them and accepts them in GLSL 3.30, which
	/// halves the compose pass's neighbour fetches; the marks are the same
	/// either way. false fetches all four neighbours.
	bool quadDerivatives = true;

	core::Validation validate() const;
};

/// \brief Times of the renderer's last operations, milliseconds, measured
/// on the host around GL calls followed by glFinish where stated.
struct GlTimings {
	double uploadMs = 0.0; ///< setInput(): textures and meshes, with glFinish.
	/// The part of uploadMs spent on the fields: divergence, upload and the
	/// simplified meshes (redone when a draw changes the connectedness radius).
	double meshMs = 0.0;
	double readbackMs = 0.0; ///< readback(): glReadPixels and conversion.
};

/// \brief Chapter 5 of the seed paper on the GPU: forward warping of each
/// image's per-pixel triangle mesh, faster motion in front, connectedness
/// weights, blending of 2 to 4 images with weights summing to 1, feathering
/// at motion discontinuities. It implements the rules written at the top of
/// cpu_renderer.cpp; with GlRendererOptions::meshTolerance 0 it draws the
/// same triangles in the same order.
///
/// Images and fields are uploaded once (setInput()); each draw() then takes
/// only the weights, so moving the in-between position costs one render.
///
/// A GlRenderer works in the OpenGL context that is current when it is
/// created (a GlContext, a GLFW window, a QOpenGLWidget's context; 3.3 core
/// or later) and every call, the destructor included, must be made with that
/// context current on the calling thread. draw() changes the framebuffer
/// binding, viewport, program, textures and depth/blend state, and leaves
/// framebuffer 0 bound; create() leaves program 0 in use.
class GlRenderer
{
public:
	/// \brief Compiles the embedded shaders in the current context.
	/// \retval core::ErrorCode::Unsupported No current context, or it is
	///         older than OpenGL 3.3 core.
	/// \retval core::ErrorCode::InvalidData A shader failed to compile or
	///         link; the message has the driver's log.
	/// \retval core::ErrorCode::InvalidArgument Invalid options.
	static core::Result<std::unique_ptr<GlRenderer>>
	create(const GlRendererOptions &options = {});

	~GlRenderer();
	GlRenderer(const GlRenderer &) = delete;
	GlRenderer &operator=(const GlRenderer &) = delete;

	/// \brief Uploads images, fields and confidence, and builds each image's
	/// mesh (simplified over all of its fields), replacing the current
	/// input. Textures and host buffers of the size they already have, and
	/// index buffers large enough, are refilled rather than made anew
	/// (software GL faults new memory in page by page, at 1080p slower than
	/// the copy).
	/// An invalid input leaves the current one; a failure during the upload
	/// leaves none.
	/// \retval core::ErrorCode::InvalidArgument As BlendInput::check().
	/// \retval core::ErrorCode::IoError GL failed (GL_OUT_OF_MEMORY, ...).
	core::Result<void> setInput(const BlendInput &input);

	/// \brief Renders the interpolation at \p weights (one per image, as
	/// warpLayers()) into the output texture; does not wait for the GPU.
	/// \retval core::ErrorCode::InvalidArgument No input, weights invalid
	///         (checkWeights()), a needed field missing, invalid options.
	/// \retval core::ErrorCode::IoError GL failed.
	core::Result<void> draw(std::span<const float> weights, const RenderOptions &options = {});

	/// \brief The last draw() as CV_8UC3 (waits for it).
	/// \retval core::ErrorCode::InvalidArgument Nothing drawn yet.
	/// \retval core::ErrorCode::IoError GL failed.
	core::Result<cv::Mat> readback();

	/// \brief draw() then readback().
	core::Result<cv::Mat> render(std::span<const float> weights,
	                             const RenderOptions &options = {});

	/// \brief The CPU reference's renderLayers() on the GPU: uploads each
	/// layer's image and pre-scaled displacement, draws, reads back. Layers
	/// with weight 0 are skipped as there. Replaces the current input.
	/// \retval core::ErrorCode::InvalidArgument As renderLayers(), or more
	///         than 4 layers.
	core::Result<cv::Mat> renderLayers(const std::vector<WarpLayer> &layers,
	                                   const RenderOptions &options = {});

	/// \brief Waits until every GL command issued so far has finished.
	void finish();

	/// \brief GL name of the RGBA8 output texture (row 0 = image row 0 at the
	/// bottom in GL terms; a viewer draws it with a vertical flip), 0 before
	/// the first setInput().
	unsigned outputTexture() const;

	/// \brief Size of the current input (0 x 0 before setInput()).
	cv::Size size() const;

	/// \brief Triangles in image \p i's mesh (after simplification).
	std::size_t triangleCount(std::size_t i) const;

	const GlTimings &timings() const;

	/// \brief GL_RENDERER and GL_VERSION of the context it runs in.
	const std::string &description() const;

private:
	struct Impl;
	explicit GlRenderer(std::unique_ptr<Impl> impl);
	std::unique_ptr<Impl> impl_;
};

} // namespace timeslice::effects
