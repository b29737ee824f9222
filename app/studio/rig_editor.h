// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The rig editor page: the rig's recording settings and a form per camera,
// checked by the rig parser; its message is shown at the field it names.
#pragma once

#include <filesystem>
#include <map>

#include <QFutureWatcher>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QWidget>

#include "rig_draft.h"
#include "timeslice/capture/source.h"

class QComboBox;
class QFormLayout;

namespace timeslice::studio {

/// \brief What asking the backends for their devices found.
struct Discovery {
	std::vector<capture::DeviceInfo> devices;
	QStringList problems; ///< "backend: why it could not be asked".
};

/// \brief Asks \p backend (every backend when empty) for its devices, as
/// `timeslice cameras` does.
Discovery discoverCameras(const std::string &backend);

/// \brief A one-line summary of \p caps ("formats bgr8; 1x1..4096x4096; 0..240 fps; exposure").
QString capabilityText(const capture::Capabilities &caps);

/// \brief Edits a rig file.
class RigEditor : public QWidget
{
	Q_OBJECT
public:
	explicit RigEditor(QWidget *parent = nullptr);

	/// \brief Shows \p rig (its file becomes the one save() writes).
	void setRig(const capture::Rig &rig);
	/// \brief The form's values.
	RigDraft draft() const;
	/// \brief Checks the form with the rig parser and shows the outcome.
	DraftCheck check();
	/// \brief Checks, then writes the rig to \p file (nothing is written
	/// when the check fails).
	/// \return The error shown, or "" when saved.
	QString saveAs(const std::filesystem::path &file);
	/// \brief saveAs() the rig's own file.
	QString save() { return saveAs(file_); }
	const std::filesystem::path &file() const { return file_; }

	/// \brief The editor of \p field of camera \p camera (-1: the rig's settings).
	QWidget *fieldWidget(const FieldRef &field) const;
	/// \brief The message under the form ("" when the rig is valid).
	QString message() const { return message_->text(); }
	/// \brief The camera whose form is shown.
	int currentCamera() const { return cameraList_->currentRow(); }
	void selectCamera(int camera);

	/// \brief Sets the text of \p field (for tests and scripted edits).
	void setFieldText(const FieldRef &field, const QString &text);

	/// \brief Lists the devices of \p backend ("" = all) on a worker thread;
	/// discovered() follows.
	void discover(const QString &backend);
	/// \brief The devices listed by the last discover().
	const Discovery &discovery() const { return discovery_; }
	/// \brief Adds device \p index of discovery() to the rig as a new camera.
	bool addDiscovered(int index);

signals:
	/// \brief The form checked valid as \p rig (after an edit, a load or a save).
	void rigChanged(const timeslice::capture::Rig &rig);
	/// \brief The rig was saved to \p file.
	void saved(const QString &file);
	/// \brief discover() is done.
	void discovered();

private:
	void showCamera(int camera);
	void storeCamera();
	void markField(const FieldRef &field);
	void addCamera();
	void removeCamera();
	void edited();

	std::filesystem::path file_;
	RigDraft draft_;
	int shown_ = -1;
	bool loading_ = false;

	QLineEdit *name_;
	QComboBox *codec_;
	QLineEdit *queueDepth_;
	QLineEdit *minFreeMb_;
	QListWidget *cameraList_;
	std::map<std::string, QWidget *> cameraFields_;
	QComboBox *backend_;
	QComboBox *format_;
	QLabel *message_;
	QLabel *fileLabel_;
	QComboBox *discoverBackend_;
	QListWidget *devices_;
	QFutureWatcher<Discovery> discoverWatcher_;
	Discovery discovery_;
	QWidget *marked_ = nullptr;
};

} // namespace timeslice::studio
Q_DECLARE_METATYPE(timeslice::capture::Rig)
