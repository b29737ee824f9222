// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/gl_context.h"

#include <string>
#include <utility>
#include <vector>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

namespace timeslice::effects {

struct GlContext::Impl {
	EGLDisplay display = EGL_NO_DISPLAY;
	EGLContext context = EGL_NO_CONTEXT;
	std::string description;

	bool open(EGLDisplay candidate, const std::string &origin, std::string &notes);

	~Impl()
	{
		if (display == EGL_NO_DISPLAY)
			return;
		eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
		// No eglTerminate: a display is shared by every context of the
		// process on it, and terminating it would break the others.
		if (context != EGL_NO_CONTEXT)
			eglDestroyContext(display, context);
	}
};

namespace {

std::string eglErrorName(EGLint error)
{
	switch (error) {
	case EGL_NOT_INITIALIZED:
		return "EGL_NOT_INITIALIZED";
	case EGL_BAD_ACCESS:
		return "EGL_BAD_ACCESS";
	case EGL_BAD_ALLOC:
		return "EGL_BAD_ALLOC";
	case EGL_BAD_ATTRIBUTE:
		return "EGL_BAD_ATTRIBUTE";
	case EGL_BAD_CONFIG:
		return "EGL_BAD_CONFIG";
	case EGL_BAD_CONTEXT:
		return "EGL_BAD_CONTEXT";
	case EGL_BAD_DISPLAY:
		return "EGL_BAD_DISPLAY";
	case EGL_BAD_MATCH:
		return "EGL_BAD_MATCH";
	case EGL_BAD_PARAMETER:
		return "EGL_BAD_PARAMETER";
	default:
		return "EGL error " + std::to_string(error);
	}
}

bool hasExtension(const char *list, const std::string &name)
{
	if (!list)
		return false;
	const std::string all = std::string(" ") + list + " ";
	return all.find(" " + name + " ") != std::string::npos;
}

/// One display to try, and how it was found (for the description and errors).
struct Candidate {
	EGLDisplay display;
	std::string origin;
};

std::vector<Candidate> candidateDisplays(std::string &notes)
{
	std::vector<Candidate> out;
	const char *clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
	auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
	        eglGetProcAddress("eglGetPlatformDisplayEXT"));
	if (getPlatformDisplay && hasExtension(clientExtensions, "EGL_EXT_platform_device")) {
		auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(
		        eglGetProcAddress("eglQueryDevicesEXT"));
		EGLint count = 0;
		EGLDeviceEXT devices[16];
		if (queryDevices && queryDevices(16, devices, &count)) {
			for (EGLint i = 0; i < count; ++i) {
				EGLDisplay d = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT,
				                                  devices[i], nullptr);
				if (d != EGL_NO_DISPLAY)
					out.push_back({ d, "EGL device " + std::to_string(i) });
			}
		} else {
			notes += "eglQueryDevicesEXT: " + eglErrorName(eglGetError()) + "; ";
		}
	}
	if (getPlatformDisplay && hasExtension(clientExtensions, "EGL_MESA_platform_surfaceless")) {
		EGLDisplay d = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA,
		                                  EGL_DEFAULT_DISPLAY, nullptr);
		if (d != EGL_NO_DISPLAY)
			out.push_back({ d, "EGL surfaceless platform" });
	}
	if (EGLDisplay d = eglGetDisplay(EGL_DEFAULT_DISPLAY); d != EGL_NO_DISPLAY)
		out.push_back({ d, "EGL default display" });
	return out;
}

} // namespace

/// Tries one display: initialise, bind OpenGL, make a 3.3+ core context
/// without a surface.
bool GlContext::Impl::open(EGLDisplay candidate, const std::string &origin, std::string &notes)
{
	EGLDisplay d = candidate;
	EGLint major = 0, minor = 0;
	if (!eglInitialize(d, &major, &minor)) {
		notes += origin + ": eglInitialize: " + eglErrorName(eglGetError()) + "; ";
		return false;
	}
	const char *extensions = eglQueryString(d, EGL_EXTENSIONS);
	if (!hasExtension(extensions, "EGL_KHR_surfaceless_context") ||
	    !hasExtension(extensions, "EGL_KHR_no_config_context") || !eglBindAPI(EGL_OPENGL_API)) {
		notes += origin + ": no surfaceless OpenGL (needs EGL_KHR_surfaceless_context and "
		                  "EGL_KHR_no_config_context); ";
		return false;
	}
	// Ask for the newest core profile first; 3.3 is the minimum the shaders need.
	const EGLint versions[][2] = { { 4, 5 }, { 4, 1 }, { 3, 3 } };
	for (const auto &version : versions) {
		const EGLint attributes[] = { EGL_CONTEXT_MAJOR_VERSION,
			                      version[0],
			                      EGL_CONTEXT_MINOR_VERSION,
			                      version[1],
			                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
			                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
			                      EGL_NONE };
		EGLContext made =
		        eglCreateContext(d, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
		if (made == EGL_NO_CONTEXT)
			continue;
		if (!eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, made)) {
			notes += origin + ": eglMakeCurrent: " + eglErrorName(eglGetError()) + "; ";
			eglDestroyContext(d, made);
			continue;
		}
		display = d;
		context = made;
		const auto *renderer = reinterpret_cast<const char *>(glGetString(GL_RENDERER));
		const auto *glVersion = reinterpret_cast<const char *>(glGetString(GL_VERSION));
		description = std::string(renderer ? renderer : "unknown renderer") + ", " +
		              (glVersion ? glVersion : "unknown version") + " (" + origin + ")";
		return true;
	}
	notes += origin + ": no OpenGL 3.3 core context: " + eglErrorName(eglGetError()) + "; ";
	return false;
}

GlContext::GlContext(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{}

GlContext::~GlContext() = default;

core::Result<std::unique_ptr<GlContext>> GlContext::createHeadless()
{
	std::string notes;
	const std::vector<Candidate> candidates = candidateDisplays(notes);
	for (const Candidate &candidate : candidates) {
		auto impl = std::make_unique<Impl>();
		if (impl->open(candidate.display, candidate.origin, notes))
			return std::unique_ptr<GlContext>(new GlContext(std::move(impl)));
	}
	if (candidates.empty())
		notes += "no EGL display found; ";
	return core::makeError(core::ErrorCode::Unsupported,
	                       "no headless OpenGL context: " + notes.substr(0, notes.size() - 2));
}

core::Result<void> GlContext::makeCurrent()
{
	if (!eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context))
		return core::makeError(core::ErrorCode::Unsupported,
		                       "eglMakeCurrent: " + eglErrorName(eglGetError()));
	return {};
}

const std::string &GlContext::description() const
{
	return impl_->description;
}

} // namespace timeslice::effects
