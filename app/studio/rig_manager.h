// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The rig manager page: the live preview grid, arm / record / stop, take
// naming and slate, disk space and time left, warnings and the log.
#pragma once

#include <filesystem>
#include <map>
#include <vector>

#include <QLabel>
#include <QLineEdit>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSpinBox>
#include <QWidget>

#include "camera_tile.h"
#include "rig_session.h"
#include "take_model.h"

class QGridLayout;

namespace timeslice::studio {

/// \brief Runs a rig: preview, takes, warnings.
class RigManager : public QWidget
{
	Q_OBJECT
public:
	explicit RigManager(QWidget *parent = nullptr);

	/// \brief Shows \p rig's cameras (ignored while armed or recording).
	/// \return false when the rig cannot be changed now.
	bool setRig(const capture::Rig &rig);
	/// \brief The folder takes are recorded into.
	void setTakeFolder(const std::filesystem::path &folder);
	const std::filesystem::path &takeFolder() const { return takeFolder_; }

	RigSession &session() { return session_; }
	/// \brief The slate of the next take.
	core::TakeSlate slate() const;
	void setSlate(const core::TakeSlate &slate);
	/// \brief The folder name of the next take (from the slate, never an existing one).
	QString nextTakeName() const;
	/// \brief Take length for record(); 0: until stopped (for scripted runs).
	void setTakeDuration(double seconds) { durationS_ = seconds; }

	const std::vector<CameraTile *> &tiles() const { return tiles_; }
	QString logText() const { return log_->toPlainText(); }
	QString diskText() const { return disk_->text(); }

public slots:
	void arm();
	void record();
	void stop();
	/// \brief Counts the take number up.
	void nextTake();
	void log(const QString &line);

signals:
	/// \brief A take was recorded into \p dir (it may have stopped early).
	void takeRecorded(const QString &dir);

private:
	void stateChanged(RigSession::State state);
	void statusArrived(const capture::RecorderStatus &status);
	void takeFinished(bool ok, const QString &dir, const QString &message,
	                  const core::TakeManifest &manifest);

	RigSession session_;
	std::filesystem::path takeFolder_;
	double durationS_ = 0;
	std::vector<CameraTile *> tiles_;
	std::map<std::string, QString> alerts_; ///< Last alert logged per camera.
	QWidget *grid_;
	QGridLayout *gridLayout_;
	QPushButton *arm_;
	QPushButton *record_;
	QPushButton *stop_;
	QLabel *state_;
	QLabel *disk_;
	QLabel *takeName_;
	QLineEdit *scene_;
	QLineEdit *shot_;
	QSpinBox *takeNumber_;
	QLineEdit *notes_;
	QPlainTextEdit *log_;
};

} // namespace timeslice::studio
