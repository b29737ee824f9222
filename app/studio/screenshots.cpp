// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "screenshots.h"

#include <cstdio>

#include <QApplication>
#include <QElapsedTimer>

#include "main_window.h"

namespace timeslice::studio {

ScreenshotRun::ScreenshotRun(MainWindow &window, const std::filesystem::path &dir)
    : window_(window), dir_(dir)
{}

void ScreenshotRun::fail(const QString &message)
{
	std::fprintf(stderr, "timeslice-studio --screenshots: %s\n", qPrintable(message));
	QApplication::exit(1);
}

bool ScreenshotRun::grab(QWidget *page, const char *name)
{
	window_.pages().setCurrentWidget(page);
	QApplication::processEvents();
	const std::filesystem::path file = dir_ / name;
	if (!window_.grab().save(QString::fromStdString(file.string()), "PNG")) {
		fail(QStringLiteral("cannot write %1").arg(QString::fromStdString(file.string())));
		return false;
	}
	std::printf("%s\n", file.string().c_str());
	std::fflush(stdout);
	return true;
}

void ScreenshotRun::waitFor(std::function<bool()> ready, std::function<void()> then, int timeoutMs)
{
	auto *timer = new QTimer(this);
	auto clock = std::make_shared<QElapsedTimer>();
	clock->start();
	connect(timer, &QTimer::timeout, this, [this, timer, clock, ready, then, timeoutMs] {
		if (ready()) {
			timer->deleteLater();
			then();
		} else if (clock->elapsed() > timeoutMs) {
			timer->deleteLater();
			fail(QStringLiteral("timed out"));
		}
	});
	timer->start(50);
}

void ScreenshotRun::start()
{
	std::error_code ec;
	std::filesystem::create_directories(dir_, ec);
	if (!takes_.isValid())
		return fail(QStringLiteral("no temporary folder for the take"));
	window_.useRig(builtInRig());
	window_.setTakeFolder(takes_.path().toStdString());
	window_.manager().setSlate(core::TakeSlate { "1", "A", 1, "studio screenshots" });
	window_.manager().setTakeDuration(3.0);
	window_.pages().setCurrentWidget(&window_.manager());
	window_.manager().record();
	auto &manager = window_.manager();
	// While recording: every tile has a picture and a second of statistics.
	waitFor(
	        [&manager] {
		        for (const auto *tile : manager.tiles())
			        if (!tile->hasFrame() || tile->status().frames < 30)
				        return false;
		        return !manager.tiles().empty();
	        },
	        [this] {
		        if (grab(&window_.manager(), "rig-manager.png"))
			        editorPage();
	        },
	        30000);
}

void ScreenshotRun::editorPage()
{
	// The virtual backend's devices discovered, and a bad rate typed in,
	// refused with the parser's message at the field.
	window_.editor().discover(QStringLiteral("virtual"));
	waitFor([this] { return !window_.editor().discovery().devices.empty(); },
	        [this] {
		        window_.editor().setFieldText({ 1, "rate" }, QStringLiteral("-30"));
		        window_.editor().check();
		        if (!grab(&window_.editor(), "rig-editor.png"))
			        return;
		        window_.editor().setRig(window_.manager().session().rig());
		        browserPage();
	        },
	        20000);
}

void ScreenshotRun::browserPage()
{
	waitFor(
	        [this] {
		        return window_.manager().session().state() == RigSession::State::Idle &&
		               window_.browser().model().rowCount() > 0 &&
		               !window_.browser().model().loading();
	        },
	        [this] {
		        window_.browser().view().selectRow(0);
		        if (grab(&window_.browser(), "take-browser.png"))
			        viewerPage();
	        },
	        30000);
}

void ScreenshotRun::viewerPage()
{
	const auto dir = window_.browser().model().take(0).dir;
	window_.pages().setCurrentWidget(&window_.viewer());
	connect(&window_.viewer(), &TakeViewer::opened, this, [this](const QString &error) {
		if (!error.isEmpty())
			return fail(error);
		const int middle = window_.viewer().steps() / 2;
		window_.viewer().showStep(middle);
		waitFor([this, middle] { return window_.viewer().shown().step == middle; },
		        [this] {
			        if (grab(&window_.viewer(), "take-viewer.png"))
				        QApplication::exit(0);
		        },
		        20000);
	});
	window_.viewer().open(dir);
}

} // namespace timeslice::studio
