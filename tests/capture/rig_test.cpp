// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Rig files: every example in rigs/ loads; bad files fail with the file,
// line and column of the culprit.
#include "timeslice/capture/rig.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "capture_test_support.h"
#include "timeslice/core/take.h"

namespace fs = std::filesystem;
using namespace timeslice::capture;

namespace {

/// Parses \p text as "bad.yaml" and expects an error starting with
/// "bad.yaml:<line>:" that contains \p words.
void expectError(const std::string &text, int line, const std::string &words)
{
	auto rig = parseRig(text, "bad.yaml");
	ASSERT_FALSE(rig) << text;
	const std::string &msg = rig.error().message;
	EXPECT_EQ(msg.rfind("bad.yaml:" + std::to_string(line) + ":", 0), 0u) << msg;
	EXPECT_NE(msg.find(words), std::string::npos) << msg;
}

} // namespace

TEST(Rig, EveryExampleLoads)
{
	const auto backends = backendNames();
	int loaded = 0;
	for (const auto &entry : fs::directory_iterator(timeslice::test::rigsDir())) {
		if (entry.path().extension() != ".yaml")
			continue;
		auto rig = loadRig(entry.path());
		// Rigs for backends or codecs this build lacks fail only for that
		// reason.
		if (!rig) {
			const std::string &message = rig.error().message;
			const bool missingCodec =
			        !timeslice::core::ffv1StorageAvailable() &&
			        message.find("codec 'ffv1' needs") != std::string::npos;
			EXPECT_TRUE(message.find("unknown backend") != std::string::npos ||
			            missingCodec)
			        << message;
			continue;
		}
		EXPECT_FALSE(rig->cameras.empty()) << entry.path();
		EXPECT_FALSE(rig->text.empty());
		++loaded;
	}
	EXPECT_GE(loaded, 3);
}

TEST(Rig, DefaultsMergeIntoCameras)
{
	auto rig = loadRig(timeslice::test::rigsDir() / "virtual-8cam-arc.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	ASSERT_EQ(rig->cameras.size(), 8u);
	const CameraConfig &c = rig->cameras[4];
	EXPECT_EQ(c.id, "cam4");
	EXPECT_EQ(c.backend, "virtual");
	EXPECT_EQ(c.width, 960);
	EXPECT_EQ(c.height, 540);
	EXPECT_DOUBLE_EQ(c.position, 4);
	EXPECT_EQ(c.options.at("layout"), "arc");
	EXPECT_EQ(c.options.at("start_offset_ms"), "20.3");
	EXPECT_EQ(rig->recording.queueDepth, 16);
	EXPECT_EQ(rig->recording.minFreeMb, 1024u);
	EXPECT_GT(c.where.line, 0);
}

TEST(Rig, SyntaxErrorsNameLineAndColumn)
{
	expectError("version: 1\ncameras:\n  - id: a\n    size: [1, 2\n", 5, "YAML syntax error");
	expectError("version: 1\ncameras: [ { id: a }\n", 3, "YAML syntax error");
}

TEST(Rig, UnknownBackendIsNamed)
{
	expectError("version: 1\ncameras:\n  - id: a\n    backend: gopro\n", 4,
	            "unknown backend 'gopro'");
}

TEST(Rig, DuplicateIdsPointAtTheSecond)
{
	expectError("version: 1\ndefaults: { backend: virtual }\ncameras:\n  - id: a\n  - id: b\n"
	            "  - id: a\n",
	            6, "duplicate camera id (first used at line 4)");
}

TEST(Rig, AbsurdRateAndSizeAreRejected)
{
	const std::string head =
	        "version: 1\ndefaults: { backend: virtual }\ncameras:\n  - id: a\n";
	expectError(head + "    rate: 0\n", 5, "rate");
	expectError(head + "    rate: 100000\n", 5, "out of range");
	expectError(head + "    size: [100000, 10]\n", 5, "size 100000x10");
	expectError(head + "    size: [-4, 480]\n", 5, "out of range");
	expectError(head + "    format: bayer_rggb8\n    size: [641, 480]\n", 6, "even width");
	expectError(head + "    rate: fast\n", 5, "'fast' is not a number");
	expectError(head + "    format: yuv9\n", 5, "unknown pixel format");
}

TEST(Rig, UnknownKeysAndWrongVersionAreErrors)
{
	expectError("version: 1\ncameras:\n  - id: a\n    backend: virtual\n    framerate: 30\n", 5,
	            "unknown key 'framerate'");
	expectError("version: 2\ncameras: []\n", 1, "rig version 2");
	auto noCams = parseRig("version: 1\ncameras: []\n", "bad.yaml");
	ASSERT_FALSE(noCams);
	EXPECT_NE(noCams.error().message.find("no cameras"), std::string::npos);
}

TEST(Rig, MissingFileIsNotFound)
{
	auto rig = loadRig("/nonexistent/rig.yaml");
	ASSERT_FALSE(rig);
	EXPECT_EQ(rig.error().code, timeslice::core::ErrorCode::NotFound);
	EXPECT_NE(rig.error().message.find("/nonexistent/rig.yaml"), std::string::npos);
}

TEST(Rig, PositionsOnALineOnAnArcAndInAPlane)
{
	auto rig = parseRig("version: 1\n"
	                    "defaults: { backend: virtual }\n"
	                    "cameras:\n"
	                    "  - { id: a }\n"
	                    "  - { id: b, position: 3.5 }\n"
	                    "  - { id: c, angle_deg: -12 }\n"
	                    "  - { id: d, position: [1, 2] }\n",
	                    "rig.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	const auto &cams = rig->cameras;
	EXPECT_FALSE(cams[0].positionGiven); // At its index: the order may be estimated.
	EXPECT_EQ(cams[0].position, 0);
	EXPECT_TRUE(cams[1].positionGiven);
	EXPECT_EQ(cams[1].position, 3.5);
	EXPECT_FALSE(cams[1].positionY);
	EXPECT_TRUE(cams[2].positionGiven);
	EXPECT_EQ(cams[2].angleDeg.value_or(0), -12);
	EXPECT_TRUE(cams[3].positionGiven);
	EXPECT_EQ(cams[3].position, 1);
	EXPECT_EQ(cams[3].positionY.value_or(0), 2);
	expectError("version: 1\ncameras:\n  - { id: a, backend: virtual, position: [1, 2, 3] }\n",
	            3, "position must be a number or [x, y]");
}

TEST(Rig, ListOptionsReachTheBackendAsCommaSeparatedText)
{
	auto rig =
	        parseRig("version: 1\ncameras:\n  - { id: a, backend: virtual, options: { flash: "
	                 "[400, 1520.5] } }\n",
	                 "rig.yaml");
	ASSERT_TRUE(rig) << rig.error().message;
	EXPECT_EQ(rig->cameras[0].options.at("flash"), "400, 1520.5");
}
