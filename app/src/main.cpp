// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice: the command-line front end of the Timeslice studio.
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.h"

int main(int argc, char **argv)
{
	CLI::App app {
		"Timeslice: perception-based image interpolation (Stich, Linz, Wallraven, "
		"Magnor).\nTurns takes of unsynchronized cameras into frozen moments, slow motion, "
		"time ramps and exposures; solves dense perceptual correspondence fields between "
		"images and renders in-between frames.\n\nExamples:\n"
		"  timeslice demo\n"
		"  timeslice align takes/t1 --method visual && timeslice solve takes/t1 --jobs 2\n"
		"  timeslice shot new frozen_moment takes/t1 -o frozen.json\n"
		"  timeslice render frozen.json -o frozen.mp4\n"
		"  timeslice field a.png b.png -o a_to_b.flo --visualize a_to_b.png\n"
		"  timeslice interpolate a.png b.png --t 0.5 -o middle.png\n"
		"  timeslice interpolate a.png b.png --frames 7 -o inbetweens/\n"
		"  timeslice eval ../shared/data --sets middlebury-other,templering-1"
	};
	app.require_subcommand(1);
	app.set_version_flag("--version", "timeslice 0.1.0");

	std::vector<timeslice::app::Command> commands;
	commands.push_back(timeslice::app::addFieldCommand(app));
	commands.push_back(timeslice::app::addInterpolateCommand(app));
	commands.push_back(timeslice::app::addEvalCommand(app));
	commands.push_back(timeslice::app::addOptionsCommand(app));
	commands.push_back(timeslice::app::addCamerasCommand(app));
	commands.push_back(timeslice::app::addRecordCommand(app));
	commands.push_back(timeslice::app::addTakeCommand(app));
	commands.push_back(timeslice::app::addImportCommand(app));
	commands.push_back(timeslice::app::addAlignCommand(app));
	commands.push_back(timeslice::app::addSolveCommand(app));
	commands.push_back(timeslice::app::addLatticeCommand(app));
	commands.push_back(timeslice::app::addShotCommand(app));
	commands.push_back(timeslice::app::addRenderCommand(app));
	commands.push_back(timeslice::app::addDemoCommand(app));

	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e);
	}
	for (const auto &command : commands)
		if (command.parser->parsed())
			return command.run();
	return 1;
}
