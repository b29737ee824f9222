// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "rig_editor.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <set>

#include <QComboBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QPushButton>
#include <QVBoxLayout>
#include <QtConcurrent>

#include "timeslice/capture/source.h"

namespace timeslice::studio {

namespace {

QString text(const std::string &s)
{
	return QString::fromStdString(s);
}

std::string str(const QString &s)
{
	return s.toStdString();
}

/// The widget's text, for line edits and editable combo boxes alike.
std::string valueOf(QWidget *w)
{
	if (auto *line = qobject_cast<QLineEdit *>(w))
		return str(line->text());
	if (auto *combo = qobject_cast<QComboBox *>(w))
		return str(combo->currentText());
	return {};
}

void setValue(QWidget *w, const QString &value)
{
	if (auto *line = qobject_cast<QLineEdit *>(w))
		line->setText(value);
	else if (auto *combo = qobject_cast<QComboBox *>(w))
		combo->setCurrentText(value);
}

} // namespace

Discovery discoverCameras(const std::string &backend)
{
	Discovery d;
	const std::vector<std::string> names =
	        backend.empty() ? capture::backendNames() : std::vector<std::string> { backend };
	for (const auto &name : names) {
		auto b = capture::createBackend(name);
		if (!b) {
			d.problems << text(b.error().message);
			continue;
		}
		auto devices = (*b)->enumerate();
		if (!devices) {
			d.problems << text(name + ": " + devices.error().message);
			continue;
		}
		for (auto &device : *devices) {
			if (device.backend.empty())
				device.backend = name;
			d.devices.push_back(std::move(device));
		}
	}
	return d;
}

QString capabilityText(const capture::Capabilities &caps)
{
	QStringList formats;
	for (auto f : caps.formats)
		formats << text(std::string(core::pixelFormatName(f)));
	return QStringLiteral("formats %1; %2x%3..%4x%5; %6..%7 fps%8%9")
	        .arg(formats.join(QLatin1Char(',')))
	        .arg(caps.minSize.width)
	        .arg(caps.minSize.height)
	        .arg(caps.maxSize.width)
	        .arg(caps.maxSize.height)
	        .arg(caps.minRate)
	        .arg(caps.maxRate)
	        .arg(caps.exposure ? QStringLiteral("; exposure") : QString {})
	        .arg(caps.gain ? QStringLiteral("; gain") : QString {});
}

RigEditor::RigEditor(QWidget *parent) : QWidget(parent)
{
	auto *layout = new QVBoxLayout(this);
	fileLabel_ = new QLabel(this);
	layout->addWidget(fileLabel_);

	auto *settings = new QGroupBox(tr("Rig and recording"), this);
	auto *settingsForm = new QFormLayout(settings);
	name_ = new QLineEdit(settings);
	codec_ = new QComboBox(settings);
	codec_->setEditable(true);
	codec_->addItems({ QStringLiteral("raw"), QStringLiteral("ffv1") });
	queueDepth_ = new QLineEdit(settings);
	minFreeMb_ = new QLineEdit(settings);
	settingsForm->addRow(tr("Name"), name_);
	settingsForm->addRow(tr("Codec"), codec_);
	settingsForm->addRow(tr("Queue depth (frames)"), queueDepth_);
	settingsForm->addRow(tr("Minimum free disk (MB)"), minFreeMb_);
	layout->addWidget(settings);

	auto *cameras = new QGroupBox(tr("Cameras"), this);
	auto *camerasLayout = new QHBoxLayout(cameras);
	auto *listColumn = new QVBoxLayout;
	cameraList_ = new QListWidget(cameras);
	cameraList_->setMaximumWidth(160);
	listColumn->addWidget(cameraList_);
	auto *add = new QPushButton(tr("Add camera"), cameras);
	auto *remove = new QPushButton(tr("Remove camera"), cameras);
	listColumn->addWidget(add);
	listColumn->addWidget(remove);
	camerasLayout->addLayout(listColumn);

	auto *cameraForm = new QFormLayout;
	auto line = [&](const char *field, const QString &label, const QString &tip) {
		auto *edit = new QLineEdit(cameras);
		edit->setPlaceholderText(tip);
		cameraFields_[field] = edit;
		cameraForm->addRow(label, edit);
		connect(edit, &QLineEdit::editingFinished, this, &RigEditor::edited);
		return edit;
	};
	line("id", tr("Id"), tr("names the camera's folder in a take"));
	backend_ = new QComboBox(cameras);
	backend_->setEditable(true);
	for (const auto &name : capture::backendNames())
		backend_->addItem(text(name));
	cameraFields_["backend"] = backend_;
	cameraForm->addRow(tr("Backend"), backend_);
	line("device", tr("Device"), tr("device node, address, file or scene"));
	format_ = new QComboBox(cameras);
	format_->setEditable(true);
	format_->addItems(
	        { QStringLiteral("bgr8"), QStringLiteral("mono8"), QStringLiteral("bayer_rggb8") });
	cameraFields_["format"] = format_;
	cameraForm->addRow(tr("Pixel format"), format_);
	line("width", tr("Width (px)"), {});
	line("height", tr("Height (px)"), {});
	line("rate", tr("Rate (fps)"), {});
	line("position", tr("Position"), tr("index along the rig (default: its order)"));
	line("exposure_us", tr("Exposure (µs)"), tr("device default"));
	line("gain", tr("Gain (dB)"), tr("device default"));
	line("options", tr("Options"), tr("key: value, key: value"));
	for (auto *combo : { backend_, format_, codec_ })
		connect(combo, &QComboBox::activated, this, &RigEditor::edited);
	for (auto *edit : { name_, queueDepth_, minFreeMb_ })
		connect(edit, &QLineEdit::editingFinished, this, &RigEditor::edited);
	camerasLayout->addLayout(cameraForm, 1);
	layout->addWidget(cameras, 1);

	auto *discover = new QGroupBox(tr("Discover cameras"), this);
	auto *discoverLayout = new QVBoxLayout(discover);
	auto *discoverBar = new QHBoxLayout;
	discoverBackend_ = new QComboBox(discover);
	discoverBackend_->addItem(tr("all backends"), QString {});
	for (const auto &name : capture::backendNames())
		discoverBackend_->addItem(text(name), text(name));
	auto *find = new QPushButton(tr("Find"), discover);
	auto *addFound = new QPushButton(tr("Add to rig"), discover);
	discoverBar->addWidget(discoverBackend_);
	discoverBar->addWidget(find);
	discoverBar->addWidget(addFound);
	discoverBar->addStretch(1);
	discoverLayout->addLayout(discoverBar);
	devices_ = new QListWidget(discover);
	devices_->setMaximumHeight(90);
	discoverLayout->addWidget(devices_);
	layout->addWidget(discover);
	connect(find, &QPushButton::clicked, this,
	        [this] { this->discover(discoverBackend_->currentData().toString()); });
	connect(addFound, &QPushButton::clicked, this,
	        [this] { addDiscovered(devices_->currentRow()); });
	connect(devices_, &QListWidget::itemDoubleClicked, this,
	        [this] { addDiscovered(devices_->currentRow()); });
	connect(&discoverWatcher_, &QFutureWatcher<Discovery>::finished, this, [this] {
		discovery_ = discoverWatcher_.result();
		devices_->clear();
		for (const auto &d : discovery_.devices)
			devices_->addItem(QStringLiteral("%1  %2  %3 — %4")
			                          .arg(text(d.backend), text(d.device),
			                               text(d.description),
			                               capabilityText(d.capabilities)));
		for (const auto &problem : discovery_.problems) {
			auto *item =
			        new QListWidgetItem(tr("(cannot ask: %1)").arg(problem), devices_);
			item->setFlags(Qt::NoItemFlags);
		}
		if (discovery_.devices.empty() && discovery_.problems.empty())
			devices_->addItem(tr("(no devices found)"));
		emit discovered();
	});

	message_ = new QLabel(this);
	message_->setWordWrap(true);
	message_->setTextInteractionFlags(Qt::TextSelectableByMouse);
	layout->addWidget(message_);

	auto *buttons = new QHBoxLayout;
	auto *checkButton = new QPushButton(tr("Check"), this);
	auto *saveButton = new QPushButton(tr("Save"), this);
	auto *saveAsButton = new QPushButton(tr("Save as…"), this);
	buttons->addStretch(1);
	buttons->addWidget(checkButton);
	buttons->addWidget(saveButton);
	buttons->addWidget(saveAsButton);
	layout->addLayout(buttons);

	connect(cameraList_, &QListWidget::currentRowChanged, this, [this](int row) {
		storeCamera();
		showCamera(row);
	});
	connect(add, &QPushButton::clicked, this, &RigEditor::addCamera);
	connect(remove, &QPushButton::clicked, this, &RigEditor::removeCamera);
	connect(checkButton, &QPushButton::clicked, this, [this] { check(); });
	connect(saveButton, &QPushButton::clicked, this, [this] {
		if (file_.empty()) {
			const QString f = QFileDialog::getSaveFileName(this, tr("Save rig"), {},
			                                               tr("Rig files (*.yaml)"));
			if (!f.isEmpty())
				saveAs(str(f));
			return;
		}
		save();
	});
	connect(saveAsButton, &QPushButton::clicked, this, [this] {
		const QString f = QFileDialog::getSaveFileName(
		        this, tr("Save rig as"), text(file_.string()), tr("Rig files (*.yaml)"));
		if (!f.isEmpty())
			saveAs(str(f));
	});
}

void RigEditor::setRig(const capture::Rig &rig)
{
	loading_ = true;
	file_ = rig.file;
	fileLabel_->setText(file_.empty() ? tr("Rig: (built in, not saved yet)")
	                                  : tr("Rig file: %1").arg(text(file_.string())));
	draft_ = draftFromRig(rig);
	name_->setText(text(draft_.name));
	codec_->setCurrentText(text(draft_.codec));
	queueDepth_->setText(text(draft_.queueDepth));
	minFreeMb_->setText(text(draft_.minFreeMb));
	shown_ = -1;
	cameraList_->clear();
	for (const auto &c : draft_.cameras)
		cameraList_->addItem(text(c.id));
	cameraList_->setCurrentRow(draft_.cameras.empty() ? -1 : 0);
	markField({ -1, "" });
	message_->clear();
	loading_ = false;
}

void RigEditor::showCamera(int camera)
{
	shown_ = camera;
	const bool valid = camera >= 0 && camera < static_cast<int>(draft_.cameras.size());
	const CameraDraft c =
	        valid ? draft_.cameras[static_cast<std::size_t>(camera)] : CameraDraft {};
	const std::map<std::string, std::string> values {
		{ "id", c.id },         { "backend", c.backend },   { "device", c.device },
		{ "format", c.format }, { "width", c.width },       { "height", c.height },
		{ "rate", c.rate },     { "position", c.position }, { "exposure_us", c.exposureUs },
		{ "gain", c.gain },     { "options", c.options },
	};
	for (const auto &[field, widget] : cameraFields_) {
		setValue(widget, text(values.at(field)));
		widget->setEnabled(valid);
	}
}

void RigEditor::storeCamera()
{
	if (shown_ < 0 || shown_ >= static_cast<int>(draft_.cameras.size()))
		return;
	CameraDraft &c = draft_.cameras[static_cast<std::size_t>(shown_)];
	c.id = valueOf(cameraFields_.at("id"));
	c.backend = valueOf(cameraFields_.at("backend"));
	c.device = valueOf(cameraFields_.at("device"));
	c.format = valueOf(cameraFields_.at("format"));
	c.width = valueOf(cameraFields_.at("width"));
	c.height = valueOf(cameraFields_.at("height"));
	c.rate = valueOf(cameraFields_.at("rate"));
	c.position = valueOf(cameraFields_.at("position"));
	c.exposureUs = valueOf(cameraFields_.at("exposure_us"));
	c.gain = valueOf(cameraFields_.at("gain"));
	c.options = valueOf(cameraFields_.at("options"));
	if (auto *item = cameraList_->item(shown_))
		item->setText(text(c.id));
}

RigDraft RigEditor::draft() const
{
	RigDraft d = draft_;
	d.name = valueOf(name_);
	d.codec = valueOf(codec_);
	d.queueDepth = valueOf(queueDepth_);
	d.minFreeMb = valueOf(minFreeMb_);
	const_cast<RigEditor *>(this)->storeCamera();
	d.cameras = draft_.cameras;
	return d;
}

void RigEditor::selectCamera(int camera)
{
	cameraList_->setCurrentRow(camera);
}

QWidget *RigEditor::fieldWidget(const FieldRef &field) const
{
	if (field.camera < 0) {
		if (field.field == "name")
			return name_;
		if (field.field == "codec")
			return codec_;
		if (field.field == "queue_depth")
			return queueDepth_;
		if (field.field == "min_free_mb")
			return minFreeMb_;
		return nullptr;
	}
	// "size" is two boxes; the parser names the pair: mark the width.
	const std::string name = field.field == "size" ? "width" : field.field;
	const auto it = cameraFields_.find(name);
	return it == cameraFields_.end() ? nullptr : it->second;
}

void RigEditor::setFieldText(const FieldRef &field, const QString &value)
{
	if (field.camera >= 0 && field.camera != currentCamera())
		selectCamera(field.camera);
	if (QWidget *w = fieldWidget(field))
		setValue(w, value);
	storeCamera();
}

void RigEditor::markField(const FieldRef &field)
{
	if (marked_) {
		marked_->setStyleSheet({});
		marked_->setToolTip({});
		marked_ = nullptr;
	}
	if (field.field.empty())
		return;
	if (field.camera >= 0 && field.camera != currentCamera())
		selectCamera(field.camera);
	QWidget *w = fieldWidget(field);
	if (!w)
		return;
	w->setStyleSheet(QStringLiteral("background: #ffd6d6; border: 2px solid #c03030;"));
	w->setToolTip(message_->text());
	w->setFocus();
	marked_ = w;
}

DraftCheck RigEditor::check()
{
	const std::string source = file_.empty() ? std::string("studio rig") : file_.string();
	DraftCheck result = checkDraft(draft(), source);
	if (result.ok) {
		markField({ -1, "" });
		message_->setStyleSheet(QStringLiteral("color: #207020;"));
		message_->setText(tr("The rig is valid: %n camera(s).", nullptr,
		                     static_cast<int>(result.rig.cameras.size())));
		result.rig.file = file_;
	} else {
		message_->setStyleSheet(QStringLiteral("color: #c03030; font-weight: bold;"));
		message_->setText(text(result.message));
		markField(result.field);
	}
	return result;
}

QString RigEditor::saveAs(const std::filesystem::path &file)
{
	DraftCheck result = check();
	if (!result.ok)
		return text(result.message);
	if (file.empty())
		return tr("No file to save to");
	const std::string yaml = draftToYaml(draft()).text;
	const std::filesystem::path tmp = file.string() + ".tmp";
	{
		std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
		out << yaml;
		if (!out.flush()) {
			std::error_code ec;
			std::filesystem::remove(tmp, ec);
			const QString error =
			        tr("%1: cannot write the rig").arg(text(file.string()));
			message_->setText(error);
			return error;
		}
	}
	std::error_code ec;
	std::filesystem::rename(tmp, file, ec);
	if (ec) {
		const QString error = tr("%1: %2").arg(text(file.string()), text(ec.message()));
		message_->setText(error);
		return error;
	}
	file_ = file;
	fileLabel_->setText(tr("Rig file: %1").arg(text(file_.string())));
	message_->setText(tr("Saved %1").arg(text(file.string())));
	if (auto rig = capture::loadRig(file); rig)
		emit rigChanged(*rig);
	emit saved(text(file.string()));
	return {};
}

void RigEditor::discover(const QString &backend)
{
	if (discoverWatcher_.isRunning())
		return;
	devices_->clear();
	devices_->addItem(tr("(asking the backends…)"));
	const std::string name = backend.toStdString();
	discoverWatcher_.setFuture(QtConcurrent::run([name] { return discoverCameras(name); }));
}

bool RigEditor::addDiscovered(int index)
{
	if (index < 0 || index >= static_cast<int>(discovery_.devices.size()))
		return false;
	const capture::DeviceInfo &d = discovery_.devices[static_cast<std::size_t>(index)];
	const capture::Capabilities &caps = d.capabilities;
	storeCamera();
	CameraDraft c;
	std::set<std::string> ids;
	for (const auto &cam : draft_.cameras)
		ids.insert(cam.id);
	for (int k = static_cast<int>(draft_.cameras.size());; ++k)
		if (c.id = "cam" + std::to_string(k); !ids.contains(c.id))
			break;
	c.backend = d.backend;
	c.device = d.device;
	if (!caps.formats.empty())
		c.format = std::string(core::pixelFormatName(caps.formats.front()));
	c.width = std::to_string(std::clamp(640, caps.minSize.width, caps.maxSize.width));
	c.height = std::to_string(std::clamp(480, caps.minSize.height, caps.maxSize.height));
	char rate[32];
	std::snprintf(rate, sizeof(rate), "%g", std::clamp(30.0, caps.minRate, caps.maxRate));
	c.rate = rate;
	draft_.cameras.push_back(c);
	cameraList_->addItem(text(c.id));
	cameraList_->setCurrentRow(cameraList_->count() - 1);
	edited();
	return true;
}

void RigEditor::addCamera()
{
	storeCamera();
	CameraDraft c = draft_.cameras.empty() ? CameraDraft {} : draft_.cameras.back();
	c.id = "cam" + std::to_string(draft_.cameras.size());
	c.position.clear();
	draft_.cameras.push_back(c);
	cameraList_->addItem(text(c.id));
	cameraList_->setCurrentRow(cameraList_->count() - 1);
}

void RigEditor::removeCamera()
{
	const int row = cameraList_->currentRow();
	if (row < 0)
		return;
	shown_ = -1;
	draft_.cameras.erase(draft_.cameras.begin() + row);
	delete cameraList_->takeItem(row);
	showCamera(cameraList_->currentRow());
}

void RigEditor::edited()
{
	if (loading_)
		return;
	const DraftCheck result = check();
	if (result.ok)
		emit rigChanged(result.rig);
}

} // namespace timeslice::studio
