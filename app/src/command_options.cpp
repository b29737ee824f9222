// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice options [--preset P]: every solver option and its default.
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"

namespace timeslice::app {

Command addOptionsCommand(CLI::App &app)
{
	auto preset = std::make_shared<std::string>(core::presetName(core::kDefaultPreset));
	CLI::App *cmd = app.add_subcommand(
	        "options", "List every solver option with its value in a preset; change any of "
	                   "them on field, interpolate and eval with --opt name=value");
	cmd->add_option("--preset", *preset, "Preset whose values to show")
	        ->check(CLI::IsMember({ "perceptual", "hybrid", "flow" }))
	        ->capture_default_str();
	return { cmd, [preset] {
		        auto options = solverOptions(*preset, {});
		        if (!options)
			        return fail(options.error());
		        std::printf("Solver options of preset %s:\n%s", preset->c_str(),
		                    core::describeSolverOptions(*options).c_str());
		        return 0;
		} };
}

} // namespace timeslice::app
