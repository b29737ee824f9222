// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "main_window.h"

#include <QApplication>
#include <QCloseEvent>
#include <QDir>
#include <QFileDialog>
#include <QMenuBar>
#include <QMessageBox>
#include <QSettings>
#include <QStatusBar>
#include <QToolBar>

namespace timeslice::studio {

namespace {

const char *const kBuiltInRig =
        R"(# The studio's built-in rig: four virtual cameras of one scene on an arc.
version: 1
name: studio-virtual-4cam
recording: { codec: raw, queue_depth: 32, min_free_mb: 256 }
defaults:
  backend: virtual
  device: scene
  format: bayer_rggb8
  size: [320, 240]
  rate: 30
  exposure_us: 8000
  options: { seed: 11, layout: arc, step_deg: 6, radius_m: 4, paced: true }
cameras:
  - { id: cam0, position: 0, options: { start_offset_ms: 0.0 } }
  - { id: cam1, position: 1, options: { start_offset_ms: 9.5 } }
  - { id: cam2, position: 2, options: { start_offset_ms: 3.3 } }
  - { id: cam3, position: 3, options: { start_offset_ms: 17.0 } }
)";

} // namespace

capture::Rig builtInRig()
{
	auto rig = capture::parseRig(kBuiltInRig, "built-in rig");
	if (!rig)
		return {};
	rig->file.clear(); // not a file: saving it asks for one
	return *rig;
}

MainWindow::MainWindow(const StudioOptions &options, QWidget *parent)
    : QMainWindow(parent), options_(options)
{
	setWindowTitle(tr("Timeslice Studio"));
	pages_ = new QTabWidget(this);
	manager_ = new RigManager(pages_);
	editor_ = new RigEditor(pages_);
	browser_ = new TakeBrowser(pages_);
	viewer_ = new TakeViewer(pages_);
	pages_->addTab(manager_, tr("Rig manager"));
	pages_->addTab(editor_, tr("Rig editor"));
	pages_->addTab(browser_, tr("Takes"));
	pages_->addTab(viewer_, tr("Viewer"));
	setCentralWidget(pages_);

	QMenu *file = menuBar()->addMenu(tr("&File"));
	QAction *openRigAction = file->addAction(tr("&Open rig…"), this, [this] {
		const QString f = QFileDialog::getOpenFileName(this, tr("Open rig"), {},
		                                               tr("Rig files (*.yaml *.yml)"));
		if (!f.isEmpty())
			openRig(f.toStdString());
	});
	openRigAction->setShortcut(QKeySequence::Open);
	QAction *saveRig = file->addAction(tr("&Save rig"), this, [this] {
		pages_->setCurrentWidget(editor_);
		editor_->save();
	});
	saveRig->setShortcut(QKeySequence::Save);
	file->addAction(tr("Built-in virtual rig"), this, [this] { useRig(builtInRig()); });
	file->addAction(tr("Take &folder…"), this, [this] {
		const QString f = QFileDialog::getExistingDirectory(
		        this, tr("Take folder"),
		        QString::fromStdString(manager_->takeFolder().string()));
		if (!f.isEmpty())
			setTakeFolder(f.toStdString());
	});
	file->addSeparator();
	QAction *quit = file->addAction(tr("&Quit"), this, &QWidget::close);
	quit->setShortcut(QKeySequence::Quit);

	QMenu *rigMenu = menuBar()->addMenu(tr("&Rig"));
	arm_ = rigMenu->addAction(tr("&Arm"), manager_, &RigManager::arm);
	arm_->setShortcut(Qt::Key_F5);
	record_ = rigMenu->addAction(tr("&Record"), manager_, &RigManager::record);
	record_->setShortcut(Qt::Key_F6);
	stop_ = rigMenu->addAction(tr("&Stop"), manager_, &RigManager::stop);
	stop_->setShortcut(Qt::Key_F7);
	nextTake_ = rigMenu->addAction(tr("&Next take"), manager_, &RigManager::nextTake);
	nextTake_->setShortcut(Qt::Key_F8);
	for (QAction *a : { arm_, record_, stop_, nextTake_ })
		a->setShortcutContext(Qt::ApplicationShortcut);
	QToolBar *bar = addToolBar(tr("Rig"));
	bar->setObjectName(QStringLiteral("rigToolBar"));
	bar->addAction(arm_);
	bar->addAction(record_);
	bar->addAction(stop_);
	bar->addAction(nextTake_);

	connect(editor_, &RigEditor::rigChanged, this, [this](const capture::Rig &rig) {
		if (!manager_->setRig(rig))
			manager_->log(tr("The edited rig applies once the rig is stopped"));
	});
	connect(editor_, &RigEditor::saved, this, [this](const QString &f) {
		statusBar()->showMessage(tr("Saved %1").arg(f), 5000);
	});
	connect(manager_, &RigManager::takeRecorded, this, [this](const QString &dir) {
		pendingSelect_ = dir.toStdString();
		browser_->model().refresh();
	});
	connect(&browser_->model(), &TakeModel::loaded, this, [this] {
		if (!pendingSelect_.empty() && browser_->select(pendingSelect_))
			pendingSelect_.clear();
	});
	connect(browser_, &TakeBrowser::openTake, this, &MainWindow::openTake);
	connect(viewer_, &TakeViewer::opened, this, [this](const QString &error) {
		if (!error.isEmpty())
			statusBar()->showMessage(error, 10000);
	});
	connect(browser_, &TakeBrowser::folderChosen, this,
	        [this](const QString &f) { setTakeFolder(f.toStdString()); });
	connect(&manager_->session(), &RigSession::armFailed, this, [this](const QString &message) {
		statusBar()->showMessage(tr("Arming failed: %1").arg(message), 10000);
	});
	connect(&manager_->session(), &RigSession::takeFinished, this,
	        [this](bool ok, const QString &, const QString &message) {
		        if (!ok)
			        statusBar()->showMessage(tr("Take not recorded: %1").arg(message),
			                                 10000);
	        });

	// Where to start: the command line, else what was used last.
	QSettings settings;
	std::filesystem::path rigFile = options_.rigFile;
	std::filesystem::path takes = options_.takesDir;
	if (options_.persist) {
		restoreGeometry(settings.value(QStringLiteral("window/geometry")).toByteArray());
		restoreState(settings.value(QStringLiteral("window/state")).toByteArray());
		if (rigFile.empty() && !options_.useBuiltInRig)
			rigFile =
			        settings.value(QStringLiteral("rig/last")).toString().toStdString();
		if (takes.empty())
			takes = settings.value(QStringLiteral("takes/folder"))
			                .toString()
			                .toStdString();
		manager_->setSlate(core::TakeSlate {
		        settings.value(QStringLiteral("slate/scene")).toString().toStdString(),
		        settings.value(QStringLiteral("slate/shot")).toString().toStdString(),
		        settings.value(QStringLiteral("slate/take"), 1).toInt(),
		        {} });
	}
	if (takes.empty())
		takes = (QDir::homePath() + QStringLiteral("/timeslice-takes")).toStdString();
	setTakeFolder(takes);
	if (rigFile.empty() || !openRig(rigFile).isEmpty())
		useRig(builtInRig());
	if (size().width() < 400)
		resize(1280, 800);
}

MainWindow::~MainWindow()
{
	manager_->session().stop();
	manager_->session().waitIdle();
}

QString MainWindow::openRig(const std::filesystem::path &file)
{
	auto rig = capture::loadRig(file);
	if (!rig) {
		const QString error = QString::fromStdString(rig.error().message);
		manager_->log(tr("Cannot open the rig: %1").arg(error));
		statusBar()->showMessage(error, 10000);
		return error;
	}
	useRig(*rig);
	return {};
}

void MainWindow::useRig(const capture::Rig &rig)
{
	if (!manager_->setRig(rig)) {
		manager_->log(tr("Stop the rig before opening another"));
		return;
	}
	editor_->setRig(rig);
	setWindowTitle(tr("Timeslice Studio — %1").arg(QString::fromStdString(rig.name)));
}

void MainWindow::setTakeFolder(const std::filesystem::path &folder)
{
	manager_->setTakeFolder(folder);
	browser_->setFolder(folder);
}

void MainWindow::openTake(const QString &dir)
{
	viewer_->open(dir.toStdString());
	pages_->setCurrentWidget(viewer_);
}

void MainWindow::saveSettings()
{
	if (!options_.persist)
		return;
	QSettings settings;
	settings.setValue(QStringLiteral("window/geometry"), saveGeometry());
	settings.setValue(QStringLiteral("window/state"), saveState());
	if (!editor_->file().empty())
		settings.setValue(QStringLiteral("rig/last"),
		                  QString::fromStdString(editor_->file().string()));
	settings.setValue(QStringLiteral("takes/folder"),
	                  QString::fromStdString(manager_->takeFolder().string()));
	const core::TakeSlate slate = manager_->slate();
	settings.setValue(QStringLiteral("slate/scene"), QString::fromStdString(slate.scene));
	settings.setValue(QStringLiteral("slate/shot"), QString::fromStdString(slate.shot));
	settings.setValue(QStringLiteral("slate/take"), slate.take);
}

void MainWindow::closeEvent(QCloseEvent *event)
{
	if (manager_->session().state() == RigSession::State::Recording &&
	    QMessageBox::question(this, tr("Recording"),
	                          tr("A take is being recorded. Stop it and quit?")) !=
	            QMessageBox::Yes) {
		event->ignore();
		return;
	}
	manager_->session().stop();
	manager_->session().waitIdle();
	saveSettings();
	event->accept();
}

} // namespace timeslice::studio
