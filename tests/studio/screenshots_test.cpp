// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-studio --screenshots writes a PNG of every page, none blank or
// of one colour; --help names the options.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <QImage>
#include <gtest/gtest.h>

#include "test_support.h"

namespace fs = std::filesystem;

namespace {

class Screenshots : public timeslice::test::ScratchDirTest
{
protected:
	fs::path studio() const
	{
		const char *bin = std::getenv("TIMESLICE_BIN");
		return bin ? fs::path(bin) / "timeslice-studio" : fs::path {};
	}

	/// Runs \p args; returns the exit status and stdout.
	std::pair<int, std::string> run(const std::string &args)
	{
		const std::string command = "QT_QPA_PLATFORM=offscreen " + studio().string() + " " +
		                            args + " 2>" + (dir_ / "stderr.txt").string();
		std::string out;
		FILE *pipe = ::popen(command.c_str(), "r");
		if (!pipe)
			return { -1, {} };
		char buffer[4096];
		for (std::size_t n; (n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0;)
			out.append(buffer, n);
		const int status = ::pclose(pipe);
		return { WIFEXITED(status) ? WEXITSTATUS(status) : -1, out };
	}
};

} // namespace

TEST_F(Screenshots, EveryPageIsWrittenAndShowsSomething)
{
	if (!fs::exists(studio()))
		GTEST_SKIP() << "TIMESLICE_BIN does not hold timeslice-studio";
	const fs::path out = dir_ / "shots";
	const auto [status, printed] = run("--screenshots " + out.string());
	ASSERT_EQ(status, 0) << printed;
	for (const char *name :
	     { "rig-manager.png", "rig-editor.png", "take-browser.png", "take-viewer.png" }) {
		const fs::path file = out / name;
		ASSERT_TRUE(fs::exists(file)) << name;
		EXPECT_NE(printed.find(file.string()), std::string::npos) << printed;
		QImage image(QString::fromStdString(file.string()));
		ASSERT_FALSE(image.isNull()) << name;
		EXPECT_GE(image.width(), 800) << name;
		EXPECT_GE(image.height(), 500) << name;
		// Neither blank nor one colour: many colours, and no colour covers
		// nearly all of it.
		std::set<QRgb> colours;
		std::map<QRgb, int> counts;
		int samples = 0;
		for (int y = 0; y < image.height(); y += 3)
			for (int x = 0; x < image.width(); x += 3) {
				const QRgb c = image.pixel(x, y);
				colours.insert(c);
				++counts[c];
				++samples;
			}
		int most = 0;
		for (const auto &[c, n] : counts)
			most = std::max(most, n);
		EXPECT_GE(colours.size(), 50u) << name;
		EXPECT_LT(double(most) / samples, 0.9) << name;
	}
	// The take it recorded went to a temporary folder, not beside the PNGs.
	std::size_t files = 0;
	for (const auto &e : fs::directory_iterator(out))
		files += e.is_regular_file() ? 1 : 0;
	EXPECT_EQ(files, 4u);
}

TEST_F(Screenshots, HelpNamesTheOptions)
{
	if (!fs::exists(studio()))
		GTEST_SKIP() << "TIMESLICE_BIN does not hold timeslice-studio";
	const auto [status, printed] = run("--help");
	EXPECT_EQ(status, 0);
	for (const char *option : { "--rig", "--takes", "--screenshots", "F5", "F6", "F7", "F8" })
		EXPECT_NE(printed.find(option), std::string::npos) << option << " in\n" << printed;
}
