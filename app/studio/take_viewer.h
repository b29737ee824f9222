// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take viewer page: every camera of a take side by side at one instant,
// scrubbed with a slider; frames are read and decoded on a worker thread.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include <QFutureWatcher>
#include <QImage>
#include <QLabel>
#include <QSlider>
#include <QWidget>

#include "timeslice/core/take.h"

class QGridLayout;

namespace timeslice::studio {

/// \brief The frames of every camera shown at one step of a take.
struct ViewerFrames {
	int step = -1;
	std::vector<QImage> images; ///< Per camera; null where it holds no frame.
	std::vector<std::uint64_t> sequences;
	QString error;
};

/// \brief Shows a take's cameras side by side.
///
/// Step k shows camera 0's k-th frame and, of every other camera, the frame
/// that arrived nearest to it in host time.
class TakeViewer : public QWidget
{
	Q_OBJECT
public:
	explicit TakeViewer(QWidget *parent = nullptr);
	~TakeViewer() override;

	/// \brief Opens the take in \p dir (repairing it if its recorder was
	/// killed) on a worker thread; opened() follows.
	void open(const std::filesystem::path &dir);
	/// \brief Whether a take is being opened.
	bool opening() const { return openWatcher_.isRunning(); }
	/// \brief Number of steps (frames of the first camera).
	int steps() const;
	int step() const { return slider_->value(); }
	/// \brief Shows step \p step (clamped); frameShown() follows.
	void showStep(int step);
	/// \brief The reader of the open take (nullptr when none).
	const core::TakeReader *reader() const { return reader_.get(); }
	/// \brief What is shown now.
	const ViewerFrames &shown() const { return shown_; }

public slots:
	void stepBy(int delta) { showStep(step() + delta); }

signals:
	/// \brief Step \p step is on screen.
	void frameShown(int step);
	/// \brief The take asked for by open() is shown; \p error says why not.
	void opened(const QString &error);

private:
	void load(int step);
	void show(const std::filesystem::path &dir, core::Result<core::TakeReader> reader);

	std::shared_ptr<core::TakeReader> reader_;
	std::vector<std::vector<core::JournalRecord>> frames_;
	QSlider *slider_;
	QLabel *title_;
	QLabel *position_;
	QWidget *grid_;
	QGridLayout *gridLayout_;
	std::vector<QLabel *> pictures_;
	std::vector<QLabel *> captions_;
	QFutureWatcher<ViewerFrames> watcher_;
	QFutureWatcher<std::shared_ptr<core::Result<core::TakeReader>>> openWatcher_;
	std::filesystem::path opening_;
	std::optional<int> wanted_; ///< A step asked for while another loads.
	ViewerFrames shown_;
};

} // namespace timeslice::studio
