// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice field A B -o FIELD.{flo,exr}
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "timeslice/core/field_io.h"
#include "timeslice/core/image_io.h"

namespace timeslice::app {

namespace {

struct FieldArgs {
	std::filesystem::path a, b, output, backward, visualize, mask;
	SolveArgs solve;
};

bool fieldExtension(const std::filesystem::path &p)
{
	const auto ext = p.extension();
	return ext == ".flo" || ext == ".exr";
}

int runField(const FieldArgs &args)
{
	for (const auto *p : { &args.output, &args.backward })
		if (!p->empty() && !fieldExtension(*p))
			return fail(p->string() + ": field files must end in .flo or .exr");

	auto solved = solvePair(args.a, args.b, args.solve);
	if (!solved)
		return fail(solved.error());
	const core::FieldPair &fields = solved->fields;
	const core::SolveStats &stats = solved->stats;

	// Invalid (occluded / inconsistent) pixels stay in the field as the
	// solver's best guess; the mask tells which they are.
	if (auto ok = core::writeField(args.output, fields.flowAToB); !ok)
		return fail(ok.error());
	if (!args.backward.empty())
		if (auto ok = core::writeField(args.backward, fields.flowBToA); !ok)
			return fail(ok.error());
	if (!args.visualize.empty())
		if (auto ok =
		            core::writeImage(args.visualize, core::visualizeField(fields.flowAToB));
		    !ok)
			return fail(ok.error());
	if (!args.mask.empty())
		if (auto ok = core::writeImage(args.mask, fields.validA); !ok)
			return fail(ok.error());
	if (!args.solve.quiet)
		std::fprintf(
		        stderr,
		        "edglets %d / %d, segments %d / %d, matched %d / %d, translets %d / %d\n",
		        stats.edgletsA, stats.edgletsB, stats.segmentsA, stats.segmentsB,
		        stats.matchedAToB, stats.matchedBToA, stats.transletsAToB,
		        stats.transletsBToA);
	return 0;
}

} // namespace

Command addFieldCommand(CLI::App &app)
{
	auto args = std::make_shared<FieldArgs>();
	CLI::App *cmd = app.add_subcommand(
	        "field", "Solve the dense correspondence field from image A to image B.\n"
	                 "The field is in pixels on A's grid: A(p) corresponds to B(p + d(p)).");
	cmd->add_option("A", args->a, "First image")->required();
	cmd->add_option("B", args->b, "Second image")->required();
	cmd->add_option("-o,--output", args->output,
	                "Field A->B: Middlebury .flo or 2-channel float .exr (channels u, v)")
	        ->required();
	cmd->add_option("--backward", args->backward, "Also write the field B->A (.flo or .exr)");
	cmd->add_option("--visualize", args->visualize, "Also write a colour-wheel image of A->B");
	cmd->add_option("--mask", args->mask,
	                "Also write A's validity mask (255 = consistent both ways, 0 = occluded)");
	addSolveOptions(*cmd, args->solve);
	return { cmd, [args] { return runField(*args); } };
}

} // namespace timeslice::app
