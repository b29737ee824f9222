// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// One camera's live tile: its latest frame, painted with QPainter, and its
// fps, dropped frames, drift, exposure and gain; lost and drops shown in colour.
#pragma once

#include <QImage>
#include <QWidget>

#include "timeslice/capture/recorder.h"

namespace timeslice::studio {

/// \brief A camera's preview tile.
class CameraTile : public QWidget
{
	Q_OBJECT
public:
	CameraTile(const capture::CameraConfig &config, QWidget *parent = nullptr);

	void setFrame(const QImage &image, quint64 sequence);
	void setStatus(const capture::CameraStatus &status);
	/// \brief Clears the counters (a new take or preview).
	void reset();

	const capture::CameraStatus &status() const { return status_; }
	/// \brief The line under the picture ("30.0 fps  dropped 0 (0.0 %) ...").
	QString statsText() const;
	/// \brief "lost: <message>", "drops above 5 %", "drops above 1 %" or "".
	QString alertText() const;
	quint64 lastSequence() const { return sequence_; }
	bool hasFrame() const { return !image_.isNull(); }

	QSize sizeHint() const override { return QSize(340, 290); }

protected:
	void paintEvent(QPaintEvent *event) override;

private:
	capture::CameraConfig config_;
	capture::CameraStatus status_;
	QImage image_;
	quint64 sequence_ = 0;
};

} // namespace timeslice::studio
