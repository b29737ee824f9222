// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// A fuzz target without libFuzzer: feeds every file named on the command
// line (every file inside a named folder, in name order) to
// LLVMFuzzerTestOneInput once. ctest runs it over the target's seed corpus,
// so the corpus is replayed by every build, under ASan+UBSan with TS_ASAN.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size);

namespace fs = std::filesystem;

int main(int argc, char **argv)
{
	std::vector<fs::path> files;
	for (int i = 1; i < argc; ++i) {
		std::error_code ec;
		if (fs::is_directory(argv[i], ec)) {
			for (const auto &entry : fs::directory_iterator(argv[i]))
				if (entry.is_regular_file())
					files.push_back(entry.path());
		} else if (fs::is_regular_file(argv[i], ec)) {
			files.push_back(argv[i]);
		} else {
			std::fprintf(stderr, "%s: no such file or folder\n", argv[i]);
			return 2;
		}
	}
	std::sort(files.begin(), files.end());
	if (files.empty()) {
		std::fprintf(stderr, "replay: no input files\n");
		return 2;
	}
	for (const auto &file : files) {
		std::ifstream in(file, std::ios::binary);
		const std::vector<char> bytes { std::istreambuf_iterator<char>(in),
			                        std::istreambuf_iterator<char>() };
		if (!in.eof() && in.fail()) {
			std::fprintf(stderr, "%s: cannot read\n", file.c_str());
			return 2;
		}
		std::printf("replay %s (%zu bytes)\n", file.c_str(), bytes.size());
		std::fflush(stdout);
		LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t *>(bytes.data()),
		                       bytes.size());
	}
	std::printf("replayed %zu input(s)\n", files.size());
	return 0;
}
