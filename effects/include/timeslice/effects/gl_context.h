// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#pragma once

#include <memory>
#include <string>

#include "timeslice/core/result.h"

namespace timeslice::effects {

/// \brief A headless OpenGL context (3.3 core or later) through EGL, for the
/// CLI, tests and benchmarks: no window, no display server.
///
/// createHeadless() tries, in order, each EGL device (EGL_EXT_platform_device:
/// an NVIDIA GPU, or Mesa's software device), Mesa's surfaceless platform
/// and the default display, and takes the first that gives a core-profile
/// context. Rendering goes to framebuffer objects; there is no default
/// framebuffer. Windows (GLFW, Qt's QOpenGLWidget) make their own contexts
/// and need no GlContext.
class GlContext
{
public:
	/// \brief Creates the context and makes it current on the calling thread.
	/// \retval core::ErrorCode::Unsupported No EGL display initialises or none
	///         gives an OpenGL 3.3 core context; the message lists what each
	///         attempt reported (the driver's words).
	static core::Result<std::unique_ptr<GlContext>> createHeadless();

	~GlContext();
	GlContext(const GlContext &) = delete;
	GlContext &operator=(const GlContext &) = delete;

	/// \brief Makes the context current on the calling thread.
	/// \retval core::ErrorCode::Unsupported eglMakeCurrent failed.
	core::Result<void> makeCurrent();

	/// \brief GL_RENDERER and GL_VERSION, e.g. "llvmpipe (LLVM 15.0.6, 256
	/// bits), 4.5 (Core Profile) Mesa 22.3.6", and the EGL platform used.
	const std::string &description() const;

private:
	struct Impl;
	explicit GlContext(std::unique_ptr<Impl> impl);
	std::unique_ptr<Impl> impl_;
};

} // namespace timeslice::effects
