// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The editor's draft: every rig value survives draft -> YAML -> parser, typed
// text never changes the YAML's structure, and the parser's message is
// traced to the field it names.
#include "rig_draft.h"

#include <gtest/gtest.h>

#include "../capture/capture_test_support.h"

using namespace timeslice::studio;

namespace {

RigDraft twoCameras()
{
	auto rig = timeslice::capture::parseRig(timeslice::test::smallVirtualRig(2), "t.yaml");
	EXPECT_TRUE(rig) << rig.error().message;
	return draftFromRig(*rig);
}

} // namespace

TEST(RigDraft, ARigRoundTripsThroughItsDraft)
{
	auto rig = timeslice::capture::parseRig(timeslice::test::smallVirtualRig(3, "mono8"),
	                                        "t.yaml");
	ASSERT_TRUE(rig);
	const DraftCheck check = checkDraft(draftFromRig(*rig), "d.yaml");
	ASSERT_TRUE(check.ok) << check.message;
	ASSERT_EQ(check.rig.cameras.size(), 3u);
	for (std::size_t i = 0; i < 3; ++i) {
		const auto &a = rig->cameras[i];
		const auto &b = check.rig.cameras[i];
		EXPECT_EQ(a.id, b.id);
		EXPECT_EQ(a.backend, b.backend);
		EXPECT_EQ(a.format, b.format);
		EXPECT_EQ(a.width, b.width);
		EXPECT_EQ(a.height, b.height);
		EXPECT_EQ(a.rate, b.rate);
		EXPECT_EQ(a.options, b.options);
	}
	EXPECT_EQ(check.rig.recording.queueDepth, rig->recording.queueDepth);
	EXPECT_EQ(check.rig.recording.minFreeMb, rig->recording.minFreeMb);
}

TEST(RigDraft, NumbersStayNumbersAndTextCannotChangeTheStructure)
{
	RigDraft d = twoCameras();
	d.cameras[0].rate = " 1e2 ";
	d.cameras[1].rate = "+25";
	DraftCheck ok = checkDraft(d, "d.yaml");
	ASSERT_TRUE(ok.ok) << ok.message;
	EXPECT_EQ(ok.rig.cameras[0].rate, 100);
	EXPECT_EQ(ok.rig.cameras[1].rate, 25);

	// An attempt to add a key through a value is a value the parser refuses.
	d.cameras[1].rate = "30\n    gain: 5";
	DraftCheck bad = checkDraft(d, "d.yaml");
	ASSERT_FALSE(bad.ok);
	EXPECT_EQ(bad.field, (FieldRef { 1, "rate" })) << bad.message;
	d.cameras[1].rate = "30";
	d.cameras[0].id = "a\" , backend: \"v4l2";
	bad = checkDraft(d, "d.yaml");
	ASSERT_FALSE(bad.ok);
	EXPECT_EQ(bad.field, (FieldRef { 0, "id" })) << bad.message;
	// Options are one flow mapping: a line break typed in stays inside it.
	d.cameras[0].id = "c0";
	d.cameras[0].options = "seed: 5,\npaced: false";
	ok = checkDraft(d, "d.yaml");
	ASSERT_TRUE(ok.ok) << ok.message;
	EXPECT_EQ(ok.rig.cameras[0].options.at("paced"), "false");
}

TEST(RigDraft, TheParsersMessageNamesTheField)
{
	RigDraft d = twoCameras();
	d.cameras[1].height = "-4";
	DraftCheck bad = checkDraft(d, "d.yaml");
	ASSERT_FALSE(bad.ok);
	EXPECT_TRUE(bad.message.starts_with("d.yaml:")) << bad.message;
	EXPECT_EQ(bad.field, (FieldRef { 1, "size" })) << bad.message;
	d.cameras[1].height = "48";
	d.cameras[1].id = "c0"; // a duplicate id
	bad = checkDraft(d, "d.yaml");
	ASSERT_FALSE(bad.ok);
	EXPECT_EQ(bad.field.camera, 1) << bad.message;
	EXPECT_EQ(bad.field.field, "id") << bad.message;
	d.cameras[1].id = "c1";
	d.queueDepth = "0";
	bad = checkDraft(d, "d.yaml");
	ASSERT_FALSE(bad.ok);
	EXPECT_EQ(bad.field, (FieldRef { -1, "queue_depth" })) << bad.message;
}
