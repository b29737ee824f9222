// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The rig editor: a bad value is refused with the rig parser's own message,
// shown at the field it names, and nothing is saved; a good edit saves a rig
// the parser reads back with the edited values.
#include "rig_editor.h"

#include <fstream>
#include <memory>
#include <sstream>

#include <QComboBox>
#include <QSignalSpy>
#include <gtest/gtest.h>

#include "studio_test_support.h"
#include "test_support.h"

namespace fs = std::filesystem;
using namespace timeslice::studio;

namespace {

std::string slurp(const fs::path &p)
{
	std::ifstream in(p, std::ios::binary);
	std::stringstream s;
	s << in.rdbuf();
	return s.str();
}

class RigEditorTest : public timeslice::test::ScratchDirTest
{
protected:
	void SetUp() override
	{
		ScratchDirTest::SetUp();
		timeslice::test::studioApp();
		editor_ = std::make_unique<RigEditor>();
		file_ = dir_ / "rig.yaml";
		std::ofstream(file_) << timeslice::test::pacedVirtualRig(3);
		original_ = slurp(file_);
		auto rig = timeslice::capture::loadRig(file_);
		ASSERT_TRUE(rig) << rig.error().message;
		editor_->setRig(*rig);
	}

	/// What the rig parser says of the form's rig now.
	std::string parserMessage()
	{
		auto rig = timeslice::capture::parseRig(draftToYaml(editor_->draft()).text,
		                                        file_.string());
		EXPECT_FALSE(rig);
		return rig ? std::string {} : rig.error().message;
	}

	void expectRefused(const FieldRef &field, const std::string &expected)
	{
		QSignalSpy saved(editor_.get(), &RigEditor::saved);
		const QString error = editor_->save();
		EXPECT_EQ(error.toStdString(), expected);
		EXPECT_EQ(editor_->message().toStdString(), expected);
		// Shown at the field the parser names, on the camera it names.
		QWidget *w = editor_->fieldWidget(field);
		ASSERT_NE(w, nullptr);
		EXPECT_FALSE(w->styleSheet().isEmpty()) << field.field << " is not marked";
		EXPECT_EQ(w->toolTip().toStdString(), expected);
		if (field.camera >= 0) {
			EXPECT_EQ(editor_->currentCamera(), field.camera);
		}
		EXPECT_EQ(saved.count(), 0);
		EXPECT_EQ(slurp(file_), original_) << "a refused rig was written";
		EXPECT_FALSE(fs::exists(file_.string() + ".tmp"));
	}

	fs::path file_;
	std::string original_;
	std::unique_ptr<RigEditor> editor_;
};

} // namespace

TEST_F(RigEditorTest, ABadRateIsRefusedWithTheParsersMessageAndNothingIsSaved)
{
	editor_->setFieldText({ 1, "rate" }, QStringLiteral("-5"));
	const std::string expected = parserMessage();
	// The parser's own words: the file and line, the camera, the value.
	EXPECT_TRUE(expected.starts_with(file_.string() + ":")) << expected;
	EXPECT_NE(expected.find("camera 'cam1': rate -5"), std::string::npos) << expected;
	editor_->selectCamera(0); // the message must bring camera 1 back
	expectRefused({ 1, "rate" }, expected);

	// Text where a number belongs: the parser's type error, at the same field.
	editor_->setFieldText({ 1, "rate" }, QStringLiteral("fast"));
	const QString error = editor_->save();
	EXPECT_NE(error.toStdString().find(file_.string() + ":"), std::string::npos)
	        << error.toStdString();
	EXPECT_FALSE(editor_->fieldWidget({ 1, "rate" })->styleSheet().isEmpty());
	EXPECT_EQ(slurp(file_), original_);
}

TEST_F(RigEditorTest, ABadSizeIsRefusedAtTheSizeField)
{
	editor_->setFieldText({ 2, "width" }, QStringLiteral("0"));
	const std::string expected = parserMessage();
	EXPECT_NE(expected.find("cam2"), std::string::npos) << expected;
	expectRefused({ 2, "size" }, expected);
}

TEST_F(RigEditorTest, ARigLevelErrorLandsOnTheRecordingSettings)
{
	editor_->setFieldText({ -1, "codec" }, QStringLiteral("h265"));
	const std::string expected = parserMessage();
	EXPECT_NE(expected.find("h265"), std::string::npos) << expected;
	expectRefused({ -1, "codec" }, expected);
}

TEST_F(RigEditorTest, AGoodEditIsSavedAndReadsBackWithTheEditedValues)
{
	QSignalSpy changed(editor_.get(), &RigEditor::rigChanged);
	editor_->setFieldText({ 0, "rate" }, QStringLiteral("25"));
	editor_->setFieldText({ 2, "exposure_us" }, QStringLiteral("4000"));
	editor_->setFieldText({ -1, "queue_depth" }, QStringLiteral("48"));
	EXPECT_EQ(editor_->save().toStdString(), "");
	EXPECT_NE(slurp(file_), original_);
	auto rig = timeslice::capture::loadRig(file_);
	ASSERT_TRUE(rig) << rig.error().message;
	ASSERT_EQ(rig->cameras.size(), 3u);
	EXPECT_EQ(rig->cameras[0].rate, 25);
	EXPECT_EQ(rig->cameras[1].rate, 30);
	EXPECT_EQ(rig->cameras[2].exposureUs, 4000);
	EXPECT_EQ(rig->recording.queueDepth, 48);
	EXPECT_EQ(rig->cameras[1].options.at("start_offset_ms"), "8");
	EXPECT_EQ(rig->cameras[2].format, timeslice::core::PixelFormat::BayerRggb8);
	EXPECT_EQ(changed.count(), 1);
	// Every value of the draft survives a round trip through the parser.
	EXPECT_EQ(draftToYaml(draftFromRig(*rig)).text, draftToYaml(editor_->draft()).text);
}

TEST_F(RigEditorTest, DiscoveredCamerasAreWhatTimesliceCamerasListsAndJoinTheRig)
{
	QSignalSpy discovered(editor_.get(), &RigEditor::discovered);
	editor_->discover(QStringLiteral("virtual"));
	ASSERT_TRUE(discovered.wait(20000));
	auto backend = timeslice::capture::createBackend("virtual");
	ASSERT_TRUE(backend);
	auto devices = (*backend)->enumerate();
	ASSERT_TRUE(devices);
	ASSERT_EQ(editor_->discovery().devices.size(), devices->size());
	ASSERT_FALSE(devices->empty());
	EXPECT_EQ(editor_->discovery().devices[0].device, (*devices)[0].device);
	EXPECT_TRUE(editor_->discovery().problems.isEmpty());

	QSignalSpy changed(editor_.get(), &RigEditor::rigChanged);
	ASSERT_TRUE(editor_->addDiscovered(0));
	EXPECT_FALSE(editor_->addDiscovered(99));
	const RigDraft draft = editor_->draft();
	ASSERT_EQ(draft.cameras.size(), 4u);
	EXPECT_EQ(draft.cameras[3].id, "cam3");
	EXPECT_EQ(draft.cameras[3].backend, "virtual");
	EXPECT_EQ(draft.cameras[3].device, (*devices)[0].device);
	EXPECT_EQ(editor_->currentCamera(), 3);
	// The new camera makes a valid rig at once.
	ASSERT_EQ(changed.count(), 1) << editor_->message().toStdString();
	const auto rig = changed.at(0).at(0).value<timeslice::capture::Rig>();
	EXPECT_EQ(rig.cameras.size(), 4u);
}
