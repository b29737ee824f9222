// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "timeslice/core/result.h"
#include "timeslice/effects/cpu_renderer.h"
#include "timeslice/effects/gl_renderer.h"
#include "timeslice/effects/interpolation.h"

namespace timeslice::effects {

/// \brief Which implementation of chapter 5 renders.
enum class RendererKind {
	Gl, ///< GlRenderer in a headless EGL context (GPU, or Mesa llvmpipe).
	Cpu, ///< The CPU reference (renderLayers()).
};

/// \brief "gl" or "cpu".
/// \retval core::ErrorCode::InvalidArgument Anything else; the message lists the names.
core::Result<RendererKind> parseRendererKind(std::string_view name);

/// \brief One interface over both renderers for callers that render many
/// frames of one input (the CLI, exporters): set the input once, render at
/// any weights.
class Interpolator
{
public:
	/// \brief An interpolator of \p kind; Gl creates its own headless context
	/// (GlContext::createHeadless()), which becomes current on the calling
	/// thread: use the interpolator from that thread only.
	/// \retval core::ErrorCode::Unsupported Gl and no context can be made (the
	///         message says why; callers fall back to Cpu).
	/// \retval core::ErrorCode::InvalidData A shader failed to build.
	static core::Result<std::unique_ptr<Interpolator>>
	create(RendererKind kind, const GlRendererOptions &glOptions = {});

	~Interpolator();
	Interpolator(const Interpolator &) = delete;
	Interpolator &operator=(const Interpolator &) = delete;

	/// \brief As GlRenderer::setInput() (the CPU keeps a reference copy).
	core::Result<void> setInput(const BlendInput &input);

	/// \brief The interpolation at \p weights, CV_8UC3.
	/// \retval core::ErrorCode::InvalidArgument As interpolateImages().
	core::Result<cv::Mat> render(std::span<const float> weights,
	                             const RenderOptions &options = {});

	RendererKind kind() const;

	/// \brief The GL renderer's timings of its last operations (upload,
	/// readback); nullptr for the CPU renderer.
	const GlTimings *glTimings() const;

	/// \brief "CPU reference renderer" or the GL context's description.
	std::string description() const;

private:
	struct Impl;
	explicit Interpolator(std::unique_ptr<Impl> impl);
	std::unique_ptr<Impl> impl_;
};

} // namespace timeslice::effects
