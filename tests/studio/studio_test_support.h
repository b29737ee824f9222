// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// Shared by the studio's tests: one QApplication per test program, waiting
// on the event loop, and small virtual rigs.
#pragma once

#include <functional>
#include <string>

#include <QApplication>
#include <QTest>

namespace timeslice::test {

/// \brief The test program's QApplication (created on first use; the
/// platform is the environment's QT_QPA_PLATFORM, offscreen by default).
inline QApplication &studioApp()
{
	static int argc = 1;
	static char name[] = "studio_test";
	static char *argv[] = { name, nullptr };
	if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM"))
		qputenv("QT_QPA_PLATFORM", "offscreen");
	static QApplication *app = [] {
		auto *a = new QApplication(argc, argv);
		QApplication::setOrganizationName(QStringLiteral("TimesliceTest"));
		QApplication::setApplicationName(QStringLiteral("timeslice-studio-test"));
		return a;
	}();
	return *app;
}

/// \brief Runs the event loop until \p ready or \p timeoutMs pass.
inline bool waitUntil(const std::function<bool()> &ready, int timeoutMs = 20000)
{
	return QTest::qWaitFor(ready, timeoutMs);
}

/// \brief A rig of \p cameras paced virtual cameras (\p extra appended to
/// each camera's options, e.g. "fail_after: 20").
inline std::string pacedVirtualRig(int cameras, int width = 160, int height = 120,
                                   const std::string &extra = "")
{
	std::string text =
	        "version: 1\nname: paced\nrecording: { queue_depth: 32, min_free_mb: 1 }\n"
	        "defaults:\n  backend: virtual\n  format: bayer_rggb8\n  size: [" +
	        std::to_string(width) + ", " + std::to_string(height) +
	        "]\n  rate: 30\n"
	        "  options: { seed: 9, layout: arc, paced: true }\n"
	        "cameras:\n";
	for (int i = 0; i < cameras; ++i)
		text += "  - id: cam" + std::to_string(i) +
		        "\n    options: { start_offset_ms: " + std::to_string(5 + 3 * i) +
		        (extra.empty() || i != 1 ? "" : ", " + extra) + " }\n";
	return text;
}

} // namespace timeslice::test
