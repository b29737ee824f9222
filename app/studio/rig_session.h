// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The running rig behind the rig manager: arming (a live preview of every
// camera) and recording a take, both through capture::record on a worker
// thread, reported to the UI thread by signals.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include <QImage>
#include <QObject>
#include <QString>

#include "timeslice/capture/recorder.h"

namespace timeslice::studio {

/// \brief A frame of a camera as shown on a tile: BGR/Bayer/mono decoded,
/// scaled to fit \p maxSize (keeping its aspect), as an RGB QImage.
QImage previewImage(const capture::Frame &frame, QSize maxSize);

/// \brief What a camera's drops amount to: above 1 % a warning, above 5 % an error.
enum class DropLevel { Ok, Warning, Error };
/// \brief The level of \p dropped frames out of \p dropped + \p written.
DropLevel dropLevel(std::uint64_t written, std::uint64_t dropped);

/// \brief Arms and records a rig; owns the worker thread.
///
/// \context Create and call from the UI thread; signals arrive there.
class RigSession : public QObject
{
	Q_OBJECT
public:
	enum class State { Idle, Armed, Recording };
	Q_ENUM(State)

	explicit RigSession(QObject *parent = nullptr);
	~RigSession() override;

	/// \brief The rig to arm and record (only while idle).
	/// \return false while armed or recording.
	bool setRig(const capture::Rig &rig);
	const capture::Rig &rig() const { return rig_; }
	State state() const { return state_; }

	/// \brief Opens every camera and shows them live (nothing is written).
	/// \return false when not idle, or the rig has no cameras.
	bool arm();
	/// \brief Records a take into the new folder \p takeDir (stops the
	/// preview first, and arms again after the take if it was armed).
	/// \param durationS Stop after this long; 0: until stop().
	/// \return false while recording.
	bool record(const std::filesystem::path &takeDir, const core::TakeSlate &slate,
	            double durationS = 0);
	/// \brief Stops the take, else disarms.
	void stop();
	/// \brief Waits until the worker is idle (for tests and quitting).
	void waitIdle();

	/// \brief Preview tile size (frames are scaled on the worker side).
	void setPreviewSize(QSize size) { previewSize_ = size; }

signals:
	void stateChanged(timeslice::studio::RigSession::State state);
	/// \brief The latest frame of camera \p camera (rig order).
	void previewFrame(int camera, const QImage &image, quint64 sequence);
	void status(const timeslice::capture::RecorderStatus &status);
	/// \brief A take ended; \p ok false when it could not be recorded at all.
	void takeFinished(bool ok, const QString &takeDir, const QString &message,
	                  const timeslice::core::TakeManifest &manifest);
	/// \brief Arming failed (a camera could not be opened): nothing runs.
	void armFailed(const QString &message);
	/// \brief A line for the log.
	void logLine(const QString &line);

private:
	struct Job {
		bool monitor = false;
		std::filesystem::path takeDir;
		core::TakeSlate slate;
		double durationS = 0;
	};
	void start(const Job &job);
	void finished(const Job &job, bool ok, const QString &message,
	              const core::TakeManifest &manifest);
	void setState(State state);

	capture::Rig rig_;
	State state_ = State::Idle;
	std::thread worker_;
	std::atomic<bool> stopFlag_ { false };
	std::atomic<QSize> previewSize_ { QSize(320, 240) };
	std::optional<Job> pending_; ///< A take to start once the preview has stopped.
	bool rearm_ = false; ///< Arm again after the take.
	bool running_ = false; ///< The worker runs a job.
};

} // namespace timeslice::studio

Q_DECLARE_METATYPE(timeslice::capture::RecorderStatus)
Q_DECLARE_METATYPE(timeslice::core::TakeManifest)
