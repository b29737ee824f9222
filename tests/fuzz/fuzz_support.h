// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Helpers of the fuzz targets: a scratch folder for readers that take a
// path, and the input written into a file there.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace timeslice::fuzz {

/// \brief A folder of this process under the temporary folder, removed at exit.
inline const std::filesystem::path &scratchDir()
{
	struct Scratch {
		std::filesystem::path dir;
		Scratch()
		{
			std::string pattern =
			        (std::filesystem::temp_directory_path() / "timeslice-fuzz-XXXXXX")
			                .string();
			if (::mkdtemp(pattern.data()) == nullptr)
				std::abort();
			dir = pattern;
		}
		~Scratch()
		{
			std::error_code ec;
			std::filesystem::remove_all(dir, ec);
		}
	};
	static const Scratch scratch;
	return scratch.dir;
}

/// \brief Writes \p size bytes to \p path (replacing it).
inline void writeBytes(const std::filesystem::path &path, const std::uint8_t *data,
                       std::size_t size)
{
	std::ofstream out(path, std::ios::binary | std::ios::trunc);
	out.write(reinterpret_cast<const char *>(data), static_cast<std::streamsize>(size));
	if (!out)
		std::abort();
}

/// \brief The input as text.
inline std::string asText(const std::uint8_t *data, std::size_t size)
{
	return std::string(reinterpret_cast<const char *>(data), size);
}

} // namespace timeslice::fuzz
