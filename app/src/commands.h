// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The timeslice subcommands: each registers its options on the parser and
// returns a function that runs it once the command line is parsed.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace timeslice::app {

/// A registered subcommand and what runs it; run returns the exit code.
struct Command {
	CLI::App *parser = nullptr;
	std::function<int()> run;
};

Command addFieldCommand(CLI::App &app);
Command addInterpolateCommand(CLI::App &app);
Command addEvalCommand(CLI::App &app);
Command addOptionsCommand(CLI::App &app);
Command addCamerasCommand(CLI::App &app);
Command addRecordCommand(CLI::App &app);
Command addTakeCommand(CLI::App &app);
Command addImportCommand(CLI::App &app);
Command addAlignCommand(CLI::App &app);
Command addSolveCommand(CLI::App &app);
Command addLatticeCommand(CLI::App &app);
Command addShotCommand(CLI::App &app);
Command addRenderCommand(CLI::App &app);
Command addDemoCommand(CLI::App &app);

} // namespace timeslice::app
