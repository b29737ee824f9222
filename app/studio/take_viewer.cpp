// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_viewer.h"

#include <algorithm>

#include <QGridLayout>
#include <QHBoxLayout>
#include <QPushButton>
#include <QShortcut>
#include <QVBoxLayout>
#include <QtConcurrent>

#include "rig_session.h"
#include "take_model.h"
#include "timeslice/capture/source.h"

namespace timeslice::studio {

namespace {

/// Index of the record of \p records that arrived nearest to \p hostNs.
std::size_t nearest(const std::vector<core::JournalRecord> &records, std::int64_t hostNs)
{
	const auto it = std::lower_bound(
	        records.begin(), records.end(), hostNs,
	        [](const core::JournalRecord &r, std::int64_t t) { return r.hostNs < t; });
	if (it == records.end())
		return records.size() - 1;
	if (it == records.begin())
		return 0;
	const auto before = it - 1;
	return static_cast<std::size_t>(
	        (hostNs - before->hostNs <= it->hostNs - hostNs ? before : it) - records.begin());
}

} // namespace

TakeViewer::TakeViewer(QWidget *parent) : QWidget(parent)
{
	auto *layout = new QVBoxLayout(this);
	title_ = new QLabel(tr("No take open. Open one from the take browser."), this);
	layout->addWidget(title_);
	grid_ = new QWidget(this);
	gridLayout_ = new QGridLayout(grid_);
	layout->addWidget(grid_, 1);
	auto *bar = new QHBoxLayout;
	auto *back = new QPushButton(tr("◀"), this);
	auto *forward = new QPushButton(tr("▶"), this);
	back->setToolTip(tr("Previous frame (Left)"));
	forward->setToolTip(tr("Next frame (Right)"));
	slider_ = new QSlider(Qt::Horizontal, this);
	slider_->setRange(0, 0);
	position_ = new QLabel(this);
	bar->addWidget(back);
	bar->addWidget(slider_, 1);
	bar->addWidget(forward);
	bar->addWidget(position_);
	layout->addLayout(bar);
	connect(back, &QPushButton::clicked, this, [this] { stepBy(-1); });
	connect(forward, &QPushButton::clicked, this, [this] { stepBy(1); });
	auto *left = new QShortcut(QKeySequence(Qt::Key_Left), this);
	auto *right = new QShortcut(QKeySequence(Qt::Key_Right), this);
	left->setContext(Qt::WidgetWithChildrenShortcut);
	right->setContext(Qt::WidgetWithChildrenShortcut);
	connect(left, &QShortcut::activated, this, [this] { stepBy(-1); });
	connect(right, &QShortcut::activated, this, [this] { stepBy(1); });
	connect(slider_, &QSlider::valueChanged, this, &TakeViewer::load);
	connect(&openWatcher_,
	        &QFutureWatcher<std::shared_ptr<core::Result<core::TakeReader>>>::finished, this,
	        [this] { show(opening_, std::move(*openWatcher_.result())); });
	connect(&watcher_, &QFutureWatcher<ViewerFrames>::finished, this, [this] {
		shown_ = watcher_.result();
		for (std::size_t c = 0; c < pictures_.size() && c < shown_.images.size(); ++c) {
			QLabel *p = pictures_[c];
			if (shown_.images[c].isNull())
				p->setText(tr("(no frame)"));
			else
				p->setPixmap(QPixmap::fromImage(shown_.images[c]));
			captions_[c]->setText(QStringLiteral("%1  frame %2")
			                              .arg(QString::fromStdString(
			                                      reader_->manifest().cameras[c].id))
			                              .arg(shown_.sequences[c]));
		}
		position_->setText(shown_.error.isEmpty()
		                           ? tr("%1 / %2").arg(shown_.step + 1).arg(steps())
		                           : shown_.error);
		const int done = shown_.step;
		if (wanted_) {
			const int next = *wanted_;
			wanted_.reset();
			if (next != done)
				load(next);
		}
		emit frameShown(done);
	});
}

TakeViewer::~TakeViewer()
{
	watcher_.waitForFinished();
	openWatcher_.waitForFinished();
}

void TakeViewer::open(const std::filesystem::path &dir)
{
	if (openWatcher_.isRunning())
		openWatcher_.waitForFinished(); // the later request wins, below
	opening_ = dir;
	title_->setText(tr("Opening %1…").arg(QString::fromStdString(dir.string())));
	openWatcher_.setFuture(QtConcurrent::run([dir] {
		return std::make_shared<core::Result<core::TakeReader>>(
		        core::TakeReader::open(dir));
	}));
}

void TakeViewer::show(const std::filesystem::path &dir, core::Result<core::TakeReader> reader)
{
	watcher_.waitForFinished();
	wanted_.reset();
	for (auto *w : pictures_)
		delete w->parentWidget();
	pictures_.clear();
	captions_.clear();
	frames_.clear();
	if (!reader) {
		reader_.reset();
		const QString error = QString::fromStdString(reader.error().message);
		title_->setText(tr("Cannot open the take: %1").arg(error));
		slider_->setRange(0, 0);
		emit opened(error);
		return;
	}
	reader_ = std::make_shared<core::TakeReader>(std::move(*reader));
	const auto &m = reader_->manifest();
	for (std::size_t c = 0; c < m.cameras.size(); ++c)
		frames_.push_back(reader_->frames(c));
	title_->setText(
	        tr("<b>%1</b> — %2 cameras%3%4")
	                .arg(QString::fromStdString(dir.filename().string()).toHtmlEscaped())
	                .arg(m.cameras.size())
	                .arg(m.slate.empty() ? QString {}
	                                     : QStringLiteral(" — ") + slateText(m.slate))
	                .arg(reader_->repairNote().empty()
	                             ? QString {}
	                             : tr(" (repaired: %1)")
	                                       .arg(QString::fromStdString(
	                                               reader_->repairNote()))));
	const int n = static_cast<int>(m.cameras.size());
	const int columns = n <= 1 ? 1 : n <= 4 ? 2 : n <= 9 ? 3 : 4;
	for (int c = 0; c < n; ++c) {
		auto *cell = new QWidget(grid_);
		auto *v = new QVBoxLayout(cell);
		auto *picture = new QLabel(cell);
		picture->setAlignment(Qt::AlignCenter);
		picture->setMinimumSize(160, 120);
		auto *caption = new QLabel(cell);
		v->addWidget(picture, 1);
		v->addWidget(caption);
		gridLayout_->addWidget(cell, c / columns, c % columns);
		pictures_.push_back(picture);
		captions_.push_back(caption);
	}
	{
		const QSignalBlocker block(slider_);
		slider_->setRange(0, std::max(0, steps() - 1));
		slider_->setValue(0);
	}
	load(0);
	emit opened({});
}

int TakeViewer::steps() const
{
	return frames_.empty() ? 0 : static_cast<int>(frames_.front().size());
}

void TakeViewer::showStep(int step)
{
	slider_->setValue(std::clamp(step, 0, std::max(0, steps() - 1)));
	if (slider_->value() == shown_.step && !watcher_.isRunning())
		emit frameShown(shown_.step);
}

void TakeViewer::load(int step)
{
	if (!reader_)
		return;
	if (watcher_.isRunning()) {
		wanted_ = step;
		return;
	}
	const auto reader = reader_;
	const auto frames = frames_;
	const QSize size(std::max(160, grid_->width() / 2 - 24),
	                 std::max(120, grid_->height() / 2 - 40));
	watcher_.setFuture(QtConcurrent::run([reader, frames, step, size] {
		ViewerFrames out;
		out.step = step;
		const auto &m = reader->manifest();
		const std::int64_t at = !frames.empty() && step < static_cast<int>(frames[0].size())
		                                ? frames[0][static_cast<std::size_t>(step)].hostNs
		                                : 0;
		for (std::size_t c = 0; c < m.cameras.size(); ++c) {
			QImage image;
			std::uint64_t sequence = 0;
			if (!frames[c].empty()) {
				const auto &record =
				        frames[c][c == 0 ? static_cast<std::size_t>(step)
				                         : nearest(frames[c], at)];
				sequence = record.sequence;
				if (auto bytes = reader->readFrame(c, record); bytes) {
					capture::Frame f;
					f.format = m.cameras[c].format;
					f.width = m.cameras[c].width;
					f.height = m.cameras[c].height;
					f.data = std::move(*bytes);
					image = previewImage(f, size);
				} else {
					out.error = QString::fromStdString(bytes.error().message);
				}
			}
			out.images.push_back(image);
			out.sequences.push_back(sequence);
		}
		return out;
	}));
}

} // namespace timeslice::studio
