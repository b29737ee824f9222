// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-studio --screenshots DIR: records a short take with the
// built-in virtual rig and writes a PNG of every page.
#pragma once

#include <filesystem>
#include <functional>

#include <QObject>
#include <QTemporaryDir>
#include <QTimer>

namespace timeslice::studio {

class MainWindow;

/// \brief Drives \p window through every page, writing rig-manager.png
/// (while recording), rig-editor.png, take-browser.png and take-viewer.png
/// into \p dir; quits the application with 0, or 1 and a message on stderr.
class ScreenshotRun : public QObject
{
	Q_OBJECT
public:
	ScreenshotRun(MainWindow &window, const std::filesystem::path &dir);
	/// \brief Starts; the application's event loop does the rest.
	void start();

private:
	void editorPage();
	void browserPage();
	void viewerPage();
	void fail(const QString &message);
	bool grab(QWidget *page, const char *name);
	void waitFor(std::function<bool()> ready, std::function<void()> then, int timeoutMs);

	MainWindow &window_;
	std::filesystem::path dir_;
	QTemporaryDir takes_;
};

} // namespace timeslice::studio
