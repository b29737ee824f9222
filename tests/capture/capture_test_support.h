// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Helpers for the capture tests: the repository's rigs folder and small
// virtual rigs written on the fly.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "timeslice/capture/source.h"

namespace timeslice::test {

/// Whether this build has the capture backend \p name (each is built only
/// where its library was found).
inline bool hasBackend(const std::string &name)
{
	const auto names = capture::backendNames();
	return std::find(names.begin(), names.end(), name) != names.end();
}

/// The repository's rigs/ folder (found from this file's location).
inline std::filesystem::path rigsDir()
{
	// ctest gives the source tree (__FILE__ is relative where ccache
	// rewrites paths against a base folder).
	if (const char *source = std::getenv("TIMESLICE_SOURCE"))
		return std::filesystem::path(source) / "rigs";
	return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "rigs";
}

/// Writes \p text to \p path and returns the path.
inline std::filesystem::path writeFile(const std::filesystem::path &path, const std::string &text)
{
	std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
	return path;
}

/// A rig of \p cameras unpaced virtual cameras at 64x48; \p extra is
/// appended to every camera's options mapping (e.g. "fail_after: 5").
inline std::string smallVirtualRig(int cameras, const std::string &format = "bayer_rggb8",
                                   const std::string &extra = "")
{
	std::string text =
	        "version: 1\nname: small\nrecording: { queue_depth: 64, min_free_mb: 1 }\n"
	        "defaults:\n  backend: virtual\n  format: " +
	        format +
	        "\n  size: [64, 48]\n  rate: 30\n"
	        "  options: { seed: 5, layout: arc, paced: false, jitter_us: 500 }\n"
	        "cameras:\n";
	for (int i = 0; i < cameras; ++i)
		text += "  - id: c" + std::to_string(i) +
		        "\n    options: { start_offset_ms: " + std::to_string(3 * i) +
		        (extra.empty() ? "" : ", " + extra) + " }\n";
	return text;
}

} // namespace timeslice::test
