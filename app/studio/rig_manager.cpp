// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "rig_manager.h"

#include <cmath>

#include <QDateTime>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QRegularExpression>
#include <QSplitter>
#include <QStorageInfo>
#include <QVBoxLayout>

namespace timeslice::studio {

namespace {

/// A slate value usable in a folder name.
QString plain(QString s)
{
	s.replace(QRegularExpression(QStringLiteral("[^A-Za-z0-9_.-]+")), QStringLiteral("-"));
	return s;
}

QString duration(double seconds)
{
	if (!std::isfinite(seconds))
		return QStringLiteral("∞");
	const auto s = static_cast<qint64>(seconds);
	return QStringLiteral("%1:%2:%3")
	        .arg(s / 3600)
	        .arg((s / 60) % 60, 2, 10, QLatin1Char('0'))
	        .arg(s % 60, 2, 10, QLatin1Char('0'));
}

} // namespace

RigManager::RigManager(QWidget *parent) : QWidget(parent)
{
	auto *layout = new QHBoxLayout(this);
	auto *split = new QSplitter(Qt::Horizontal, this);
	layout->addWidget(split);

	grid_ = new QWidget(split);
	gridLayout_ = new QGridLayout(grid_);
	gridLayout_->setSpacing(6);
	split->addWidget(grid_);

	auto *side = new QWidget(split);
	auto *sideLayout = new QVBoxLayout(side);
	auto *controls = new QGroupBox(tr("Rig"), side);
	auto *controlsLayout = new QVBoxLayout(controls);
	state_ = new QLabel(tr("idle"), controls);
	QFont big = state_->font();
	big.setPointSizeF(big.pointSizeF() * 1.4);
	big.setBold(true);
	state_->setFont(big);
	controlsLayout->addWidget(state_);
	auto *buttons = new QHBoxLayout;
	arm_ = new QPushButton(tr("Arm"), controls);
	record_ = new QPushButton(tr("Record"), controls);
	stop_ = new QPushButton(tr("Stop"), controls);
	arm_->setToolTip(tr("Open every camera and show it live (F5)"));
	record_->setToolTip(tr("Record a take with every camera (F6)"));
	stop_->setToolTip(tr("Stop the take, or disarm (F7)"));
	buttons->addWidget(arm_);
	buttons->addWidget(record_);
	buttons->addWidget(stop_);
	controlsLayout->addLayout(buttons);
	disk_ = new QLabel(controls);
	disk_->setWordWrap(true);
	controlsLayout->addWidget(disk_);
	sideLayout->addWidget(controls);

	auto *slateBox = new QGroupBox(tr("Slate"), side);
	auto *slateForm = new QFormLayout(slateBox);
	scene_ = new QLineEdit(slateBox);
	shot_ = new QLineEdit(slateBox);
	takeNumber_ = new QSpinBox(slateBox);
	takeNumber_->setRange(1, 9999);
	notes_ = new QLineEdit(slateBox);
	takeName_ = new QLabel(slateBox);
	slateForm->addRow(tr("Scene"), scene_);
	slateForm->addRow(tr("Shot"), shot_);
	slateForm->addRow(tr("Take"), takeNumber_);
	slateForm->addRow(tr("Notes"), notes_);
	slateForm->addRow(tr("Folder"), takeName_);
	sideLayout->addWidget(slateBox);

	auto *logBox = new QGroupBox(tr("Log"), side);
	auto *logLayout = new QVBoxLayout(logBox);
	log_ = new QPlainTextEdit(logBox);
	log_->setReadOnly(true);
	log_->setMaximumBlockCount(2000);
	logLayout->addWidget(log_);
	sideLayout->addWidget(logBox, 1);
	split->addWidget(side);
	split->setStretchFactor(0, 3);
	split->setStretchFactor(1, 1);

	auto updateName = [this] { takeName_->setText(nextTakeName()); };
	connect(scene_, &QLineEdit::textChanged, this, updateName);
	connect(shot_, &QLineEdit::textChanged, this, updateName);
	connect(takeNumber_, &QSpinBox::valueChanged, this, updateName);
	connect(arm_, &QPushButton::clicked, this, &RigManager::arm);
	connect(record_, &QPushButton::clicked, this, &RigManager::record);
	connect(stop_, &QPushButton::clicked, this, &RigManager::stop);
	connect(&session_, &RigSession::stateChanged, this, &RigManager::stateChanged);
	connect(&session_, &RigSession::status, this, &RigManager::statusArrived);
	connect(&session_, &RigSession::takeFinished, this, &RigManager::takeFinished);
	connect(&session_, &RigSession::logLine, this, &RigManager::log);
	connect(&session_, &RigSession::previewFrame, this,
	        [this](int camera, const QImage &image, quint64 sequence) {
		        if (camera >= 0 && camera < static_cast<int>(tiles_.size()))
			        tiles_[static_cast<std::size_t>(camera)]->setFrame(image, sequence);
	        });
	stateChanged(RigSession::State::Idle);
	updateName();
}

bool RigManager::setRig(const capture::Rig &rig)
{
	if (!session_.setRig(rig))
		return false;
	for (auto *tile : tiles_)
		delete tile;
	tiles_.clear();
	alerts_.clear();
	const int n = static_cast<int>(rig.cameras.size());
	const int columns = n <= 1 ? 1 : n <= 4 ? 2 : n <= 9 ? 3 : 4;
	for (int i = 0; i < n; ++i) {
		auto *tile = new CameraTile(rig.cameras[static_cast<std::size_t>(i)], grid_);
		gridLayout_->addWidget(tile, i / columns, i % columns);
		tiles_.push_back(tile);
	}
	log(tr("Rig '%1': %n camera(s)", nullptr, n).arg(QString::fromStdString(rig.name)));
	stateChanged(session_.state());
	return true;
}

void RigManager::setTakeFolder(const std::filesystem::path &folder)
{
	takeFolder_ = folder;
	takeName_->setText(nextTakeName());
	// The folder is made by the first take; its disk is that of its nearest parent.
	std::filesystem::path existing = folder;
	std::error_code ec;
	while (!existing.empty() && !std::filesystem::exists(existing, ec))
		existing = existing.parent_path();
	const QStorageInfo storage(QString::fromStdString(existing.string()));
	disk_->setText(tr("Takes: %1\n%2 GB free")
	                       .arg(QString::fromStdString(folder.string()))
	                       .arg(double(storage.bytesAvailable()) / 1e9, 0, 'f', 1));
}

core::TakeSlate RigManager::slate() const
{
	return core::TakeSlate { scene_->text().toStdString(), shot_->text().toStdString(),
		                 takeNumber_->value(), notes_->text().toStdString() };
}

void RigManager::setSlate(const core::TakeSlate &slate)
{
	scene_->setText(QString::fromStdString(slate.scene));
	shot_->setText(QString::fromStdString(slate.shot));
	takeNumber_->setValue(std::max(1, slate.take));
	notes_->setText(QString::fromStdString(slate.notes));
}

QString RigManager::nextTakeName() const
{
	QString base;
	if (!scene_->text().isEmpty())
		base += QStringLiteral("s") + plain(scene_->text()) + QStringLiteral("_");
	if (!shot_->text().isEmpty())
		base += plain(shot_->text()) + QStringLiteral("_");
	base += QStringLiteral("take%1").arg(takeNumber_->value(), 3, 10, QLatin1Char('0'));
	QString name = base;
	std::error_code ec;
	for (int k = 2;
	     !takeFolder_.empty() && std::filesystem::exists(takeFolder_ / name.toStdString(), ec);
	     ++k)
		name = base + QStringLiteral("-") + QString::number(k);
	return name;
}

void RigManager::arm()
{
	for (auto *tile : tiles_)
		tile->reset();
	if (session_.arm())
		log(tr("Armed: opening %n camera(s)", nullptr, static_cast<int>(tiles_.size())));
}

void RigManager::record()
{
	if (takeFolder_.empty()) {
		log(tr("No take folder: choose one first"));
		return;
	}
	const QString name = nextTakeName();
	for (auto *tile : tiles_)
		tile->reset();
	alerts_.clear();
	if (session_.record(takeFolder_ / name.toStdString(), slate(), durationS_))
		log(tr("Recording take %1 (%2)").arg(name, slateText(slate())));
}

void RigManager::stop()
{
	session_.stop();
}

void RigManager::nextTake()
{
	takeNumber_->setValue(takeNumber_->value() + 1);
}

void RigManager::log(const QString &line)
{
	log_->appendPlainText(QDateTime::currentDateTime().toString(QStringLiteral("HH:mm:ss  ")) +
	                      line);
}

void RigManager::stateChanged(RigSession::State state)
{
	const bool idle = state == RigSession::State::Idle;
	const bool hasCameras = !tiles_.empty();
	arm_->setEnabled(idle && hasCameras);
	record_->setEnabled(state != RigSession::State::Recording && hasCameras);
	stop_->setEnabled(!idle);
	switch (state) {
	case RigSession::State::Idle:
		state_->setText(tr("Idle"));
		state_->setStyleSheet({});
		break;
	case RigSession::State::Armed:
		state_->setText(tr("Armed (preview)"));
		state_->setStyleSheet(QStringLiteral("color: #c08000;"));
		break;
	case RigSession::State::Recording:
		state_->setText(tr("● Recording"));
		state_->setStyleSheet(QStringLiteral("color: #d02020;"));
		break;
	}
}

void RigManager::statusArrived(const capture::RecorderStatus &status)
{
	for (std::size_t i = 0; i < status.cameras.size() && i < tiles_.size(); ++i) {
		const capture::CameraStatus &s = status.cameras[i];
		tiles_[i]->setStatus(s);
		const QString alert = tiles_[i]->alertText();
		QString &last = alerts_[s.id];
		if (alert != last) {
			if (!alert.isEmpty())
				log(tr("Camera %1: %2").arg(QString::fromStdString(s.id), alert));
			last = alert;
		}
	}
	const bool recording = session_.state() == RigSession::State::Recording;
	const double rate = status.diskMBps * 1e6;
	const double left = rate > 0 ? double(status.freeBytes) / rate
	                             : std::numeric_limits<double>::infinity();
	disk_->setText(tr("Takes: %1\n%2 GB free, %3 MB/s %4\n%5 left at this rate%6")
	                       .arg(QString::fromStdString(takeFolder_.string()))
	                       .arg(double(status.freeBytes) / 1e9, 0, 'f', 1)
	                       .arg(status.diskMBps, 0, 'f', 1)
	                       .arg(recording ? tr("written") : tr("delivered (raw)"))
	                       .arg(duration(left))
	                       .arg(recording ? tr("\nelapsed %1").arg(duration(status.elapsedS))
	                                      : QString {}));
}

void RigManager::takeFinished(bool ok, const QString &dir, const QString &message,
                              const core::TakeManifest &manifest)
{
	if (!ok) {
		log(tr("Take not recorded: %1").arg(message));
		return;
	}
	std::uint64_t frames = 0, dropped = 0;
	for (const auto &c : manifest.cameras) {
		frames += c.frames;
		dropped += c.dropped;
		if (c.lost && !c.gaps.empty())
			log(tr("Camera %1 %2")
			            .arg(QString::fromStdString(c.id),
			                 QString::fromStdString(c.gaps.back().reason)));
	}
	log(tr("Take %1 done (%2): %3 frames, %4 dropped")
	            .arg(dir, message)
	            .arg(frames)
	            .arg(dropped));
	nextTake();
	emit takeRecorded(dir);
}

} // namespace timeslice::studio
