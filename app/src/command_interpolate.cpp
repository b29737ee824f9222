// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice interpolate A B --t 0.5 -o OUT.png | --frames N -o DIR/
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/core/image_io.h"
#include "timeslice/effects/cpu_renderer.h"
#include "timeslice/effects/interpolator.h"

namespace timeslice::app {

namespace {

struct InterpolateArgs {
	std::filesystem::path a, b, output;
	double t = 0.5;
	int frames = 0;
	bool noFeather = false;
	std::string renderer = "gl";
	SolveArgs solve;
};

int runInterpolate(const InterpolateArgs &args)
{
	const bool sequence = args.frames > 0;
	if (!sequence && args.output.extension().empty())
		return fail(args.output.string() +
		            ": output needs an image extension (.png, .tif, .exr, .jpg), or use "
		            "--frames N with a folder");

	auto kind = effects::parseRendererKind(args.renderer);
	if (!kind)
		return fail("--renderer: " + kind.error().message);

	auto solved = solvePair(args.a, args.b, args.solve, "solve: ");
	if (!solved)
		return fail(solved.error());
	const core::FieldPair &fields = solved->fields;

	effects::RenderOptions render;
	render.feather = !args.noFeather;
	auto input = effects::pairInput(solved->a, solved->b, fields.flowAToB, fields.flowBToA,
	                                fields.validA, fields.validB, render);
	if (!input)
		return fail(input.error());
	auto interpolator = effects::Interpolator::create(*kind);
	if (!interpolator && *kind == effects::RendererKind::Gl) {
		// No GL at all (no EGL display, no driver): the CPU reference gives
		// the same images, only slower.
		std::fprintf(stderr, "render: GL unavailable (%s); using the CPU renderer\n",
		             interpolator.error().message.c_str());
		interpolator = effects::Interpolator::create(effects::RendererKind::Cpu);
	}
	if (!interpolator)
		return fail(interpolator.error());
	if (auto ok = (*interpolator)->setInput(*input); !ok)
		return fail(ok.error());
	if (!args.solve.quiet)
		std::fprintf(stderr, "render: %s\n", (*interpolator)->description().c_str());
	auto renderAt = [&](double t) {
		const float weights[] = { 1.0f - static_cast<float>(t), static_cast<float>(t) };
		return (*interpolator)->render(weights, render);
	};

	if (!sequence) {
		auto frame = renderAt(args.t);
		if (!frame)
			return fail(frame.error());
		if (auto ok = core::writeImage(args.output, *frame); !ok)
			return fail(ok.error());
		return 0;
	}

	std::error_code ec;
	std::filesystem::create_directories(args.output, ec);
	if (ec)
		return fail(args.output.string() + ": cannot create folder: " + ec.message());
	for (int i = 1; i <= args.frames; ++i) {
		const double t = static_cast<double>(i) / (args.frames + 1);
		auto frame = renderAt(t);
		if (!frame)
			return fail(frame.error());
		char name[32];
		std::snprintf(name, sizeof(name), "frame_%04d.png", i);
		if (auto ok = core::writeImage(args.output / name, *frame); !ok)
			return fail(ok.error());
		if (!args.solve.quiet)
			std::fprintf(stderr, "render: frame %d/%d (t = %.4f) -> %s\n", i,
			             args.frames, t, (args.output / name).c_str());
	}
	return 0;
}

} // namespace

Command addInterpolateCommand(CLI::App &app)
{
	auto args = std::make_shared<InterpolateArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "interpolate",
	        "Render in-between images of A and B (seed paper ch. 5).\n"
	        "--t renders one image at position t (0 = A, 1 = B); --frames N renders N evenly "
	        "spaced images t = i/(N+1) into a folder as frame_0001.png ...\n"
	        "The GL renderer runs headless (EGL: a GPU, or Mesa's llvmpipe); where no GL "
	        "context can be made it falls back to the CPU reference and says so.");
	cmd->add_option("A", args->a, "First image")->required();
	cmd->add_option("B", args->b, "Second image")->required();
	cmd->add_option("-o,--output", args->output, "Output image, or folder with --frames")
	        ->required();
	auto *t = cmd->add_option("--t", args->t, "In-between position in [0, 1]")
	                  ->check(CLI::Range(0.0, 1.0))
	                  ->capture_default_str();
	cmd->add_option("--frames", args->frames, "Number of evenly spaced in-between frames")
	        ->check(CLI::Range(1, 10000))
	        ->excludes(t);
	cmd->add_flag("--no-feather", args->noFeather,
	              "Disable the low-pass at motion discontinuities (ch. 5.3)");
	cmd->add_option("--renderer", args->renderer,
	                "gl (GPU or software GL, falls back to cpu) or cpu (the reference)")
	        ->check(CLI::IsMember({ "gl", "cpu" }))
	        ->capture_default_str();
	addSolveOptions(*cmd, args->solve);
	return { cmd, [args] { return runInterpolate(*args); } };
}

} // namespace timeslice::app
