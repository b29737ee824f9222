// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The studio's window: one tab per page (rig manager, rig editor, takes,
// viewer; later parts add more), the menus, shortcuts and saved settings.
#pragma once

#include <filesystem>

#include <QAction>
#include <QMainWindow>
#include <QTabWidget>

#include "rig_editor.h"
#include "rig_manager.h"
#include "take_browser.h"
#include "take_viewer.h"

namespace timeslice::studio {

/// \brief The built-in rig: four paced virtual cameras (for a first look
/// and for --screenshots).
capture::Rig builtInRig();

/// \brief How the window starts.
struct StudioOptions {
	std::filesystem::path
	        rigFile; ///< Open this rig; empty: the last one, else the built-in rig.
	std::filesystem::path
	        takesDir; ///< Take folder; empty: the last one, else ~/timeslice-takes.
	bool useBuiltInRig = false; ///< Open the built-in rig whatever was used last.
	bool persist = true; ///< Read and write QSettings.
};

/// \brief The main window.
class MainWindow : public QMainWindow
{
	Q_OBJECT
public:
	explicit MainWindow(const StudioOptions &options, QWidget *parent = nullptr);
	~MainWindow() override;

	/// \brief Opens the rig file \p file into the editor and the manager.
	/// \return The error shown, or "".
	QString openRig(const std::filesystem::path &file);
	/// \brief Shows \p rig in the editor and the manager.
	void useRig(const capture::Rig &rig);
	void setTakeFolder(const std::filesystem::path &folder);

	RigManager &manager() { return *manager_; }
	RigEditor &editor() { return *editor_; }
	TakeBrowser &browser() { return *browser_; }
	TakeViewer &viewer() { return *viewer_; }
	QTabWidget &pages() { return *pages_; }

	QAction *armAction() const { return arm_; }
	QAction *recordAction() const { return record_; }
	QAction *stopAction() const { return stop_; }
	QAction *nextTakeAction() const { return nextTake_; }

protected:
	void closeEvent(QCloseEvent *event) override;

private:
	void saveSettings();
	void openTake(const QString &dir);

	StudioOptions options_;
	QTabWidget *pages_;
	RigManager *manager_;
	RigEditor *editor_;
	TakeBrowser *browser_;
	TakeViewer *viewer_;
	QAction *arm_;
	QAction *record_;
	QAction *stop_;
	QAction *nextTake_;
	std::filesystem::path pendingSelect_;
};

} // namespace timeslice::studio
