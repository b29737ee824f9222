// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_model.h"

#include <algorithm>

#include <QBrush>
#include <QColor>
#include <QtConcurrent>

#include "rig_session.h"
#include "timeslice/capture/source.h"

namespace timeslice::studio {

namespace fs = std::filesystem;

TakeInfo readTakeInfo(const fs::path &dir, QSize thumbSize)
{
	TakeInfo info;
	info.dir = dir;
	// Browsing never rewrites a take: a killed recorder's take is shown
	// as its journals say, and repaired only by opening it in the viewer.
	auto reader = core::TakeReader::open(dir);
	if (!reader) {
		info.error = QString::fromStdString(reader.error().message);
		return info;
	}
	info.readable = true;
	info.manifest = reader->manifest();
	for (std::size_t c = 0; c < info.manifest.cameras.size(); ++c) {
		const core::TakeCamera &cam = info.manifest.cameras[c];
		// Statistics from the journals, as the manifest would be repaired to.
		core::TakeCamera stats = cam;
		core::statsFromJournal(reader->journal(c), stats);
		info.frames += stats.frames;
		info.dropped += stats.dropped;
		info.gaps += stats.sequenceGaps;
		info.lostCameras += stats.lost ? 1 : 0;
		if (stats.frames > 0) {
			const double period = cam.rate > 0 ? 1.0 / cam.rate : 0.0;
			info.lengthS = std::max(info.lengthS,
			                        double(stats.lastHostNs - stats.firstHostNs) / 1e9 +
			                                period);
		}
		QImage thumb;
		const auto frames = reader->frames(c);
		if (!frames.empty()) {
			if (auto data = reader->readFrame(c, frames[frames.size() / 2]); data) {
				capture::Frame f;
				f.format = cam.format;
				f.width = cam.width;
				f.height = cam.height;
				f.data = std::move(*data);
				thumb = previewImage(f, thumbSize);
			}
		}
		info.thumbnails.push_back(thumb);
	}
	return info;
}

std::vector<TakeInfo> readTakeFolder(const fs::path &folder, QSize thumbSize)
{
	std::vector<TakeInfo> takes;
	std::error_code ec;
	for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
		if (it->is_directory(ec) && fs::exists(it->path() / "manifest.json", ec))
			takes.push_back(readTakeInfo(it->path(), thumbSize));
	std::sort(takes.begin(), takes.end(),
	          [](const TakeInfo &a, const TakeInfo &b) { return a.dir < b.dir; });
	return takes;
}

QString slateText(const core::TakeSlate &slate)
{
	QStringList parts;
	if (!slate.scene.empty())
		parts << QObject::tr("scene %1").arg(QString::fromStdString(slate.scene));
	if (!slate.shot.empty())
		parts << QObject::tr("shot %1").arg(QString::fromStdString(slate.shot));
	if (slate.take > 0)
		parts << QObject::tr("take %1").arg(slate.take);
	return parts.join(QStringLiteral(" / "));
}

TakeModel::TakeModel(QObject *parent) : QAbstractTableModel(parent)
{
	connect(&watcher_, &QFutureWatcher<std::vector<TakeInfo>>::finished, this, [this] {
		beginResetModel();
		takes_ = watcher_.result();
		endResetModel();
		if (again_) {
			again_ = false;
			refresh();
			return;
		}
		emit loaded();
	});
}

void TakeModel::setFolder(const fs::path &folder)
{
	folder_ = folder;
	refresh();
}

void TakeModel::refresh()
{
	if (watcher_.isRunning()) {
		again_ = true;
		return;
	}
	const fs::path folder = folder_;
	watcher_.setFuture(QtConcurrent::run([folder] { return readTakeFolder(folder); }));
}

int TakeModel::rowOf(const fs::path &dir) const
{
	for (std::size_t i = 0; i < takes_.size(); ++i)
		if (fs::weakly_canonical(takes_[i].dir) == fs::weakly_canonical(dir))
			return static_cast<int>(i);
	return -1;
}

int TakeModel::rowCount(const QModelIndex &parent) const
{
	return parent.isValid() ? 0 : static_cast<int>(takes_.size());
}

int TakeModel::columnCount(const QModelIndex &parent) const
{
	return parent.isValid() ? 0 : ColumnCount;
}

QVariant TakeModel::data(const QModelIndex &index, int role) const
{
	if (!index.isValid() || index.row() >= rowCount())
		return {};
	const TakeInfo &t = take(index.row());
	if (role == Qt::DecorationRole && index.column() == Name && !t.thumbnails.empty() &&
	    !t.thumbnails.front().isNull())
		return t.thumbnails.front().scaledToHeight(32);
	if (role == Qt::ForegroundRole && index.column() == State &&
	    (!t.readable || t.lostCameras > 0 || !t.manifest.complete))
		return QBrush(QColor(200, 40, 40));
	if (role == Qt::ToolTipRole && !t.readable)
		return t.error;
	if (role != Qt::DisplayRole)
		return {};
	switch (index.column()) {
	case Name:
		return QString::fromStdString(t.dir.filename().string());
	case Slate:
		return slateText(t.manifest.slate);
	case Length:
		return QString::number(t.lengthS, 'f', 2) + QStringLiteral(" s");
	case Cameras:
		return static_cast<int>(t.manifest.cameras.size());
	case Frames:
		return static_cast<qulonglong>(t.frames);
	case Dropped:
		return static_cast<qulonglong>(t.dropped);
	case State:
		if (!t.readable)
			return tr("unreadable");
		if (t.lostCameras > 0)
			return tr("%n camera(s) lost", nullptr, t.lostCameras);
		return t.manifest.complete ? tr("complete") : tr("incomplete");
	default:
		return {};
	}
}

QVariant TakeModel::headerData(int section, Qt::Orientation orientation, int role) const
{
	if (orientation != Qt::Horizontal || role != Qt::DisplayRole)
		return {};
	static const char *names[] = { "Take",   "Slate",   "Length", "Cameras",
		                       "Frames", "Dropped", "State" };
	return section >= 0 && section < ColumnCount ? tr(names[section]) : QVariant {};
}

} // namespace timeslice::studio
