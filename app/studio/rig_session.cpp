// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "rig_session.h"

#include <QCoreApplication>
#include <QEventLoop>
#include <QThread>

#include <opencv2/imgproc.hpp>

namespace timeslice::studio {

QImage previewImage(const capture::Frame &frame, QSize maxSize)
{
	const cv::Mat bgr = core::frameToBgr(frame.format, frame.mat());
	if (bgr.empty())
		return {};
	const double scale = std::min(
	        { 1.0, maxSize.width() / double(bgr.cols), maxSize.height() / double(bgr.rows) });
	cv::Mat small;
	if (scale < 1.0)
		cv::resize(bgr, small,
		           cv::Size(std::max(1, int(bgr.cols * scale)),
		                    std::max(1, int(bgr.rows * scale))),
		           0, 0, cv::INTER_AREA);
	else
		small = bgr;
	cv::Mat rgb;
	cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
	return QImage(rgb.data, rgb.cols, rgb.rows, static_cast<qsizetype>(rgb.step),
	              QImage::Format_RGB888)
	        .copy();
}

DropLevel dropLevel(std::uint64_t written, std::uint64_t dropped)
{
	const std::uint64_t total = written + dropped;
	if (total == 0 || dropped == 0)
		return DropLevel::Ok;
	const double share = double(dropped) / double(total);
	return share > 0.05 ? DropLevel::Error : share > 0.01 ? DropLevel::Warning : DropLevel::Ok;
}

RigSession::RigSession(QObject *parent) : QObject(parent)
{
	qRegisterMetaType<capture::RecorderStatus>();
	qRegisterMetaType<core::TakeManifest>();
}

RigSession::~RigSession()
{
	stopFlag_ = true;
	pending_.reset();
	if (worker_.joinable())
		worker_.join();
}

bool RigSession::setRig(const capture::Rig &rig)
{
	if (state_ != State::Idle || running_)
		return false;
	rig_ = rig;
	return true;
}

void RigSession::setState(State state)
{
	if (state_ == state)
		return;
	state_ = state;
	emit stateChanged(state);
}

bool RigSession::arm()
{
	if (state_ != State::Idle || running_ || rig_.cameras.empty())
		return false;
	start(Job { true, {}, {}, 0 });
	setState(State::Armed);
	return true;
}

bool RigSession::record(const std::filesystem::path &takeDir, const core::TakeSlate &slate,
                        double durationS)
{
	if (state_ == State::Recording || rig_.cameras.empty())
		return false;
	const Job job { false, takeDir, slate, durationS };
	if (running_) { // armed: the preview gives the cameras back first
		rearm_ = true;
		pending_ = job;
		stopFlag_ = true;
	} else {
		rearm_ = false;
		start(job);
	}
	setState(State::Recording);
	return true;
}

void RigSession::stop()
{
	if (state_ == State::Recording)
		rearm_ = rearm_ && pending_.has_value(); // stopped before it began: stay armed
	else
		rearm_ = false;
	pending_.reset();
	stopFlag_ = true;
	if (!running_)
		setState(State::Idle);
}

void RigSession::waitIdle()
{
	while (running_ || pending_)
		QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
}

void RigSession::start(const Job &job)
{
	if (worker_.joinable())
		worker_.join();
	stopFlag_ = false;
	running_ = true;
	const capture::Rig rig = rig_;
	worker_ = std::thread([this, rig, job] {
		capture::RecorderOptions options;
		options.monitorOnly = job.monitor;
		options.durationS = job.durationS;
		options.slate = job.slate;
		options.stopRequested = [this] { return stopFlag_.load(); };
		options.statusInterval = std::chrono::milliseconds(250);
		options.onStatus = [this](const capture::RecorderStatus &s) { emit status(s); };
		options.previewInterval = std::chrono::milliseconds(100);
		options.onPreview = [this](std::size_t camera, const capture::FramePtr &frame) {
			// Decoded and scaled here, on the recorder's preview thread.
			emit previewFrame(static_cast<int>(camera),
			                  previewImage(*frame, previewSize_), frame->sequence);
		};
		auto summary = capture::record(rig, job.takeDir, options);
		const bool ok = summary.has_value();
		const QString message = ok ? QString::fromStdString(summary->manifest.stopReason)
		                           : QString::fromStdString(summary.error().message);
		const core::TakeManifest manifest = ok ? summary->manifest : core::TakeManifest {};
		QMetaObject::invokeMethod(
		        this,
		        [this, job, ok, message, manifest] {
			        finished(job, ok, message, manifest);
		        },
		        Qt::QueuedConnection);
	});
}

void RigSession::finished(const Job &job, bool ok, const QString &message,
                          const core::TakeManifest &manifest)
{
	if (worker_.joinable())
		worker_.join();
	running_ = false;
	if (job.monitor) {
		if (!ok) {
			emit logLine(tr("Arming failed: %1").arg(message));
			emit armFailed(message);
		}
	} else {
		emit takeFinished(ok, QString::fromStdString(job.takeDir.string()), message,
		                  manifest);
	}
	if (pending_) {
		const Job next = *pending_;
		pending_.reset();
		if (!ok && job.monitor) { // the cameras did not open: no take either
			rearm_ = false;
			setState(State::Idle);
			emit takeFinished(false, QString::fromStdString(next.takeDir.string()),
			                  message, {});
			return;
		}
		start(next);
		setState(State::Recording);
		return;
	}
	if (!job.monitor && rearm_ && ok) {
		rearm_ = false;
		start(Job { true, {}, {}, 0 });
		setState(State::Armed);
		return;
	}
	rearm_ = false;
	setState(State::Idle);
}

} // namespace timeslice::studio
