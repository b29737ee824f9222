// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// timeslice-studio: the rig manager, take browser and take viewer.
#include <cstdio>

#include <QApplication>
#include <QCommandLineParser>

#include "main_window.h"
#include "screenshots.h"

int main(int argc, char **argv)
{
	QApplication app(argc, argv);
	QApplication::setOrganizationName(QStringLiteral("Timeslice"));
	QApplication::setApplicationName(QStringLiteral("timeslice-studio"));
	QApplication::setApplicationVersion(QStringLiteral("1"));

	QCommandLineParser parser;
	parser.setApplicationDescription(QStringLiteral(
	        "Timeslice Studio: watch every camera of a rig live, arm it, record takes with a "
	        "slate, see dropped frames and lost cameras at a glance; browse the takes of a "
	        "folder and scrub every camera of a take side by side.\n\n"
	        "Shortcuts: F5 arm, F6 record, F7 stop, F8 next take; Left/Right step the "
	        "viewer.\n\n"
	        "Examples:\n"
	        "  timeslice-studio --rig rigs/virtual-4cam-ffv1.yaml --takes takes/\n"
	        "  timeslice-studio --screenshots docs/studio"));
	parser.addHelpOption();
	parser.addVersionOption();
	const QCommandLineOption rig(QStringLiteral("rig"),
	                             QStringLiteral("Open this rig file (rigs/*.yaml)."),
	                             QStringLiteral("RIG.yaml"));
	const QCommandLineOption takes(
	        QStringLiteral("takes"),
	        QStringLiteral("Record takes into, and browse, this folder."),
	        QStringLiteral("DIR"));
	const QCommandLineOption screenshots(
	        QStringLiteral("screenshots"),
	        QStringLiteral("Open the built-in virtual rig, record a short take, write a PNG of "
	                       "each page into DIR and quit."),
	        QStringLiteral("DIR"));
	parser.addOption(rig);
	parser.addOption(takes);
	parser.addOption(screenshots);
	parser.process(app);

	timeslice::studio::StudioOptions options;
	options.rigFile = parser.value(rig).toStdString();
	options.takesDir = parser.value(takes).toStdString();
	if (parser.isSet(screenshots)) {
		options.useBuiltInRig = true;
		options.persist = false;
	}
	timeslice::studio::MainWindow window(options);
	if (!options.rigFile.empty() && window.manager().session().rig().file != options.rigFile) {
		// The window shows why; the command line says so too.
		std::fprintf(stderr, "timeslice-studio: cannot open %s\n", options.rigFile.c_str());
	}
	if (parser.isSet(screenshots)) {
		window.resize(1280, 800);
		window.show();
		timeslice::studio::ScreenshotRun run(window,
		                                     parser.value(screenshots).toStdString());
		run.start();
		return QApplication::exec();
	}
	window.show();
	return QApplication::exec();
}
