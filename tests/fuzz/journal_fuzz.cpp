// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Fuzz target: a camera's frame journal (journal.tsj), read by
// core::TakeReader::open from a take folder: a fixed, valid manifest of one
// 4x4 mono8 camera with four frames on disk, and the input as its journal.
// Opened (a reader never writes), then every kept frame is read and the
// frames are checked against their checksums.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "fuzz_support.h"
#include "timeslice/core/take.h"

namespace {

const std::filesystem::path &takeDir()
{
	using namespace timeslice::core;
	static const std::filesystem::path dir = [] {
		const auto d = timeslice::fuzz::scratchDir() / "take";
		std::filesystem::create_directories(d / "cam0");
		TakeManifest m;
		m.name = "fuzz";
		m.complete = true;
		TakeCamera c;
		c.id = "cam0";
		c.backend = "virtual";
		c.format = PixelFormat::Mono8;
		c.width = 4;
		c.height = 4;
		c.rate = 25;
		m.cameras.push_back(c);
		const std::string text = manifestToJson(m);
		timeslice::fuzz::writeBytes(d / "manifest.json",
		                            reinterpret_cast<const std::uint8_t *>(text.data()),
		                            text.size());
		std::vector<std::uint8_t> frames(4 * 16);
		for (std::size_t i = 0; i < frames.size(); ++i)
			frames[i] = static_cast<std::uint8_t>(i * 7);
		timeslice::fuzz::writeBytes(framesPath(d, "cam0"), frames.data(), frames.size());
		return d;
	}();
	return dir;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
	using namespace timeslice::core;
	const auto &dir = takeDir();
	timeslice::fuzz::writeBytes(journalPath(dir, "cam0"), data, size);
	auto take = TakeReader::open(dir);
	if (!take)
		return 0;
	for (const auto &record : take->frames(0)) {
		auto frame = take->readFrame(0, record);
		if (frame && frame->size() != 16)
			__builtin_trap();
	}
	// A frame that reads is never listed as damaged, and the other way round.
	if (auto damaged = take->damagedFrames(0))
		for (const auto &record : *damaged)
			if (take->readFrame(0, record))
				__builtin_trap();
	return 0;
}
