// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "camera_tile.h"

#include <QPainter>

#include "rig_session.h"

namespace timeslice::studio {

CameraTile::CameraTile(const capture::CameraConfig &config, QWidget *parent)
    : QWidget(parent), config_(config)
{
	status_.id = config.id;
	setMinimumSize(200, 170);
	setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

void CameraTile::setFrame(const QImage &image, quint64 sequence)
{
	image_ = image;
	sequence_ = sequence;
	update();
}

void CameraTile::setStatus(const capture::CameraStatus &status)
{
	status_ = status;
	update();
}

void CameraTile::reset()
{
	const std::string id = status_.id;
	status_ = {};
	status_.id = id;
	update();
}

QString CameraTile::statsText() const
{
	const std::uint64_t total = status_.frames + status_.dropped;
	const double share = total ? 100.0 * double(status_.dropped) / double(total) : 0.0;
	QString exposure = config_.exposureUs > 0 ? QString::number(config_.exposureUs, 'g', 6) +
	                                                    QStringLiteral(" µs")
	                                          : tr("auto");
	QString gain = config_.gain != 0
	                       ? QString::number(config_.gain, 'g', 4) + QStringLiteral(" dB")
	                       : tr("auto");
	return tr("%1 fps  dropped %2 (%3 %)  drift %4 ms\nexposure %5  gain %6  frames %7")
	        .arg(status_.fps, 0, 'f', 1)
	        .arg(status_.dropped)
	        .arg(share, 0, 'f', 1)
	        .arg(status_.driftMs, 0, 'f', 2)
	        .arg(exposure, gain)
	        .arg(status_.frames);
}

QString CameraTile::alertText() const
{
	if (status_.lost)
		return tr("LOST: %1").arg(QString::fromStdString(status_.error));
	switch (dropLevel(status_.frames, status_.dropped)) {
	case DropLevel::Error:
		return tr("drops above 5 %");
	case DropLevel::Warning:
		return tr("drops above 1 %");
	case DropLevel::Ok:
		break;
	}
	return {};
}

void CameraTile::paintEvent(QPaintEvent *)
{
	QPainter p(this);
	p.fillRect(rect(), QColor(24, 24, 28));
	const int footer = 2 * fontMetrics().height() + 8;
	const int header = fontMetrics().height() + 6;
	const QRect picture = rect().adjusted(4, header, -4, -footer);
	if (!image_.isNull()) {
		const QSize fit = image_.size().scaled(picture.size(), Qt::KeepAspectRatio);
		const QRect target(picture.center() - QPoint(fit.width() / 2, fit.height() / 2),
		                   fit);
		p.drawImage(target, image_);
	} else {
		p.setPen(QColor(140, 140, 150));
		p.drawText(picture, Qt::AlignCenter, tr("no picture"));
	}
	QColor frame(70, 70, 80);
	const QString alert = alertText();
	if (status_.lost)
		frame = QColor(220, 40, 40);
	else if (dropLevel(status_.frames, status_.dropped) == DropLevel::Error)
		frame = QColor(220, 40, 40);
	else if (dropLevel(status_.frames, status_.dropped) == DropLevel::Warning)
		frame = QColor(230, 160, 30);
	p.setPen(QPen(frame, 3));
	p.drawRect(rect().adjusted(1, 1, -2, -2));
	p.setPen(Qt::white);
	p.drawText(rect().adjusted(8, 2, -8, 0), Qt::AlignLeft | Qt::AlignTop,
	           QString::fromStdString(config_.id) + QStringLiteral("  ") +
	                   QString::fromStdString(config_.backend) + QStringLiteral(" ") +
	                   QString::number(config_.width) + QStringLiteral("x") +
	                   QString::number(config_.height) + QStringLiteral(" @ ") +
	                   QString::number(config_.rate, 'g', 4));
	p.setPen(QColor(210, 210, 215));
	p.drawText(rect().adjusted(8, 0, -8, -4), Qt::AlignLeft | Qt::AlignBottom, statsText());
	if (!alert.isEmpty()) {
		QFont bold = font();
		bold.setBold(true);
		p.setFont(bold);
		const QRect band(picture.left(), picture.top(), picture.width(),
		                 fontMetrics().height() + 6);
		p.fillRect(band, QColor(frame.red(), frame.green(), frame.blue(), 200));
		p.setPen(Qt::white);
		p.drawText(band.adjusted(6, 0, -6, 0), Qt::AlignVCenter | Qt::AlignLeft, alert);
	}
}

} // namespace timeslice::studio
