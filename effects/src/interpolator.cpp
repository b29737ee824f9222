// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/effects/interpolator.h"

#include <string>
#include <utility>

#include "timeslice/effects/gl_context.h"

namespace timeslice::effects {

core::Result<RendererKind> parseRendererKind(std::string_view name)
{
	if (name == "gl")
		return RendererKind::Gl;
	if (name == "cpu")
		return RendererKind::Cpu;
	return core::makeError(core::ErrorCode::InvalidArgument,
	                       "unknown renderer '" + std::string(name) + "' (expected gl or cpu)");
}

struct Interpolator::Impl {
	RendererKind kind = RendererKind::Cpu;
	// Declared before the renderer so it is destroyed after it: GL objects
	// are deleted while the context still exists.
	std::unique_ptr<GlContext> context;
	std::unique_ptr<GlRenderer> gl;
	BlendInput input;
	bool hasInput = false;
};

Interpolator::Interpolator(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{}

Interpolator::~Interpolator()
{
	if (impl_ && impl_->context)
		(void)impl_->context->makeCurrent();
}

core::Result<std::unique_ptr<Interpolator>> Interpolator::create(RendererKind kind,
                                                                 const GlRendererOptions &glOptions)
{
	auto impl = std::make_unique<Impl>();
	impl->kind = kind;
	if (kind == RendererKind::Gl) {
		auto context = GlContext::createHeadless();
		if (!context)
			return std::unexpected(context.error());
		impl->context = std::move(*context);
		auto renderer = GlRenderer::create(glOptions);
		if (!renderer)
			return std::unexpected(renderer.error());
		impl->gl = std::move(*renderer);
	}
	return std::unique_ptr<Interpolator>(new Interpolator(std::move(impl)));
}

core::Result<void> Interpolator::setInput(const BlendInput &input)
{
	if (impl_->gl)
		return impl_->gl->setInput(input);
	if (auto ok = input.check(); !ok)
		return ok;
	impl_->input = input;
	impl_->hasInput = true;
	return {};
}

core::Result<cv::Mat> Interpolator::render(std::span<const float> weights,
                                           const RenderOptions &options)
{
	if (impl_->gl)
		return impl_->gl->render(weights, options);
	if (!impl_->hasInput)
		return core::makeError(core::ErrorCode::InvalidArgument,
		                       "CPU renderer: render() before setInput()");
	return interpolateImages(impl_->input, weights, options);
}

RendererKind Interpolator::kind() const
{
	return impl_->kind;
}

const GlTimings *Interpolator::glTimings() const
{
	return impl_->gl ? &impl_->gl->timings() : nullptr;
}

std::string Interpolator::description() const
{
	if (impl_->gl)
		return "GL renderer on " + impl_->context->description();
	return "CPU reference renderer";
}

} // namespace timeslice::effects
