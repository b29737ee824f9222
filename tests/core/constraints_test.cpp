// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "timeslice/core/constraints.h"

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

namespace timeslice::core {
namespace {

namespace fs = std::filesystem;

class ConstraintsFile : public ::testing::Test
{
protected:
	void SetUp() override
	{
		dir_ = fs::temp_directory_path() /
		       ("timeslice_constraints_" + std::to_string(::getpid()) + "_" +
		        ::testing::UnitTest::GetInstance()->current_test_info()->name());
		fs::remove_all(dir_);
		fs::create_directories(dir_);
	}
	void TearDown() override { fs::remove_all(dir_); }

	fs::path write(const std::string &name, const std::string &text)
	{
		const fs::path p = dir_ / name;
		std::ofstream(p) << text;
		return p;
	}

	fs::path dir_;
};

Constraints sample()
{
	Constraints c;
	c.regions.push_back(
	        { { { 1.5f, 2.25f }, { 100.f, 2.f }, { 50.125f, 80.f } },
	          { { 11.5f, 12.25f }, { 110.f, 12.f }, { 60.f, 90.f }, { 5.f, 70.f } } });
	c.regions.push_back({ { { 0.1f, 0.2f }, { 0.3f, 0.4f }, { 1e-3f, 959.999f } },
	                      { { -1.f, -2.f }, { 3.f, 4.f }, { 5.f, -6.f } } });
	return c;
}

void expectEqual(const Constraints &a, const Constraints &b)
{
	ASSERT_EQ(a.regions.size(), b.regions.size());
	for (std::size_t k = 0; k < a.regions.size(); ++k) {
		EXPECT_EQ(a.regions[k].regionInA, b.regions[k].regionInA) << "region " << k;
		EXPECT_EQ(a.regions[k].regionInB, b.regions[k].regionInB) << "region " << k;
	}
}

TEST(Constraints, ReversedSwapsRegions)
{
	const Constraints c = sample();
	const Constraints r = c.reversed();
	ASSERT_EQ(r.regions.size(), 2u);
	EXPECT_EQ(r.regions[0].regionInA, c.regions[0].regionInB);
	EXPECT_EQ(r.regions[0].regionInB, c.regions[0].regionInA);
	EXPECT_EQ(r.regions[1].regionInA, c.regions[1].regionInB);
	expectEqual(r.reversed(), c);
	EXPECT_TRUE(Constraints {}.reversed().empty());
}

TEST_F(ConstraintsFile, RoundTripIsExact)
{
	const fs::path p = dir_ / "c.yaml";
	const Constraints c = sample();
	ASSERT_TRUE(writeConstraints(p, c).has_value());
	EXPECT_FALSE(fs::exists(dir_ / "c.yaml.tmp"));
	auto back = readConstraints(p);
	ASSERT_TRUE(back.has_value()) << back.error().message;
	expectEqual(*back, c);

	// Overwriting replaces the content.
	Constraints one;
	one.regions.push_back(c.regions[1]);
	ASSERT_TRUE(writeConstraints(p, one).has_value());
	back = readConstraints(p);
	ASSERT_TRUE(back.has_value()) << back.error().message;
	expectEqual(*back, one);
}

TEST_F(ConstraintsFile, EmptyConstraintsRoundTrip)
{
	const fs::path p = dir_ / "empty.yaml";
	ASSERT_TRUE(writeConstraints(p, Constraints {}).has_value());
	auto back = readConstraints(p);
	ASSERT_TRUE(back.has_value()) << back.error().message;
	EXPECT_TRUE(back->empty());
}

TEST_F(ConstraintsFile, ReadsTheDocumentedFormat)
{
	const fs::path p = write("doc.yaml", "version: 1\n"
	                                     "regions:\n"
	                                     "  - a: [[0, 0], [10, 0], [10, 10]]\n"
	                                     "    b: [[5, 5], [15, 5], [15, 15], [5, 15.5]]\n");
	auto c = readConstraints(p);
	ASSERT_TRUE(c.has_value()) << c.error().message;
	ASSERT_EQ(c->regions.size(), 1u);
	EXPECT_EQ(c->regions[0].regionInA.size(), 3u);
	ASSERT_EQ(c->regions[0].regionInB.size(), 4u);
	EXPECT_EQ(c->regions[0].regionInB[3], cv::Point2f(5.f, 15.5f));
}

TEST_F(ConstraintsFile, MissingFileIsNotFound)
{
	auto c = readConstraints(dir_ / "absent.yaml");
	ASSERT_FALSE(c.has_value());
	EXPECT_EQ(c.error().code, ErrorCode::NotFound);
	EXPECT_NE(c.error().message.find("absent.yaml"), std::string::npos);
}

TEST_F(ConstraintsFile, SyntaxErrorNamesFileAndLine)
{
	const fs::path p = write("broken.yaml", "version: 1\n"
	                                        "regions:\n"
	                                        "  - a: [[0, 0], [10, 0], [10, 10]\n"
	                                        "    b: [[5, 5], [15, 5], [15, 15]]\n");
	auto c = readConstraints(p);
	ASSERT_FALSE(c.has_value());
	EXPECT_EQ(c.error().code, ErrorCode::InvalidData);
	EXPECT_NE(c.error().message.find("broken.yaml:"), std::string::npos) << c.error().message;
	// The unterminated flow sequence is reported on line 3 or 4.
	const bool line = c.error().message.find("broken.yaml:3:") != std::string::npos ||
	                  c.error().message.find("broken.yaml:4:") != std::string::npos;
	EXPECT_TRUE(line) << c.error().message;
}

TEST_F(ConstraintsFile, WrongOrMissingVersionIsRejected)
{
	for (const char *text :
	     { "version: 2\nregions: []\n", "regions: []\n", "version: one\n" }) {
		auto c = readConstraints(write("v.yaml", text));
		ASSERT_FALSE(c.has_value()) << text;
		EXPECT_EQ(c.error().code, ErrorCode::InvalidData);
		EXPECT_NE(c.error().message.find("version"), std::string::npos)
		        << c.error().message;
		EXPECT_NE(c.error().message.find("v.yaml"), std::string::npos);
	}
}

TEST_F(ConstraintsFile, TooFewPointsIsRejectedWithLine)
{
	const fs::path p = write("few.yaml", "version: 1\n"
	                                     "regions:\n"
	                                     "  - a: [[0, 0], [10, 0], [10, 10]]\n"
	                                     "    b: [[5, 5], [15, 5]]\n");
	auto c = readConstraints(p);
	ASSERT_FALSE(c.has_value());
	EXPECT_EQ(c.error().code, ErrorCode::InvalidData);
	EXPECT_NE(c.error().message.find("few.yaml:4:"), std::string::npos) << c.error().message;
	EXPECT_NE(c.error().message.find("3 points"), std::string::npos) << c.error().message;
}

TEST_F(ConstraintsFile, BadPointsAreRejected)
{
	for (const char *bad :
	     { "[[0, 0], [10, 0], [10, .nan]]", "[[0, 0], [10, 0], [10, x]]",
	       "[[0, 0], [10, 0], [10]]", "[[0, 0], [10, 0], [10, .inf]]", "7" }) {
		const std::string text = std::string("version: 1\nregions:\n  - a: ") + bad +
		                         "\n    b: [[5, 5], [15, 5], [15, 15]]\n";
		auto c = readConstraints(write("bad.yaml", text));
		ASSERT_FALSE(c.has_value()) << bad;
		EXPECT_EQ(c.error().code, ErrorCode::InvalidData) << bad;
		EXPECT_NE(c.error().message.find("bad.yaml:3:"), std::string::npos)
		        << c.error().message;
	}
	auto c = readConstraints(write("nob.yaml", "version: 1\nregions:\n  - a: [[0, 0], [1, 0], "
	                                           "[1, 1]]\n"));
	ASSERT_FALSE(c.has_value());
	EXPECT_NE(c.error().message.find("'b'"), std::string::npos) << c.error().message;
}

TEST_F(ConstraintsFile, WriteRejectsInvalidPolygons)
{
	Constraints c = sample();
	c.regions[1].regionInB.pop_back();
	auto r = writeConstraints(dir_ / "w.yaml", c);
	ASSERT_FALSE(r.has_value());
	EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument);
	EXPECT_FALSE(fs::exists(dir_ / "w.yaml"));

	c = sample();
	c.regions[0].regionInA[1].x = std::numeric_limits<float>::quiet_NaN();
	EXPECT_FALSE(writeConstraints(dir_ / "w.yaml", c).has_value());
}

TEST_F(ConstraintsFile, WriteToMissingFolderFails)
{
	auto r = writeConstraints(dir_ / "no" / "such" / "c.yaml", sample());
	ASSERT_FALSE(r.has_value());
	EXPECT_EQ(r.error().code, ErrorCode::IoError);
}

} // namespace
} // namespace timeslice::core
