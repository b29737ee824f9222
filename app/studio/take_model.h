// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take browser's model: the takes of a folder, read on a worker thread
// (manifest, statistics, one thumbnail per camera), one row per take.
#pragma once

#include <filesystem>
#include <vector>

#include <QAbstractTableModel>
#include <QFutureWatcher>
#include <QImage>
#include <QString>

#include "timeslice/core/take.h"

namespace timeslice::studio {

/// \brief One take of a folder as the browser shows it.
struct TakeInfo {
	std::filesystem::path dir;
	bool readable = false;
	QString error; ///< Why it could not be read (readable false).
	core::TakeManifest manifest;
	double lengthS = 0; ///< Longest camera: first to last frame plus one frame period.
	std::uint64_t frames = 0; ///< All cameras.
	std::uint64_t dropped = 0; ///< All cameras.
	std::uint64_t gaps = 0; ///< Device sequence gaps, all cameras.
	int lostCameras = 0;
	std::vector<QImage> thumbnails; ///< Per camera (manifest order); null if it holds no frame.
};

/// \brief Reads the take in \p dir (thumbnails at most \p thumbSize).
TakeInfo readTakeInfo(const std::filesystem::path &dir, QSize thumbSize = QSize(160, 120));

/// \brief The takes (folders with a manifest.json) directly inside \p folder, sorted by name.
std::vector<TakeInfo> readTakeFolder(const std::filesystem::path &folder,
                                     QSize thumbSize = QSize(160, 120));

/// \brief "scene 4 / shot 12B / take 3" (empty slate: "").
QString slateText(const core::TakeSlate &slate);

/// \brief Table of takes: Take, Slate, Length, Cameras, Frames, Dropped, State.
class TakeModel : public QAbstractTableModel
{
	Q_OBJECT
public:
	enum Column { Name, Slate, Length, Cameras, Frames, Dropped, State, ColumnCount };
	explicit TakeModel(QObject *parent = nullptr);

	/// \brief Reads \p folder's takes on a worker thread; loaded() follows.
	void setFolder(const std::filesystem::path &folder);
	/// \brief Reads the current folder again.
	void refresh();
	const std::filesystem::path &folder() const { return folder_; }
	bool loading() const { return watcher_.isRunning(); }

	/// \brief The take of \p row.
	const TakeInfo &take(int row) const { return takes_[static_cast<std::size_t>(row)]; }
	/// \brief Row of the take in \p dir, or -1.
	int rowOf(const std::filesystem::path &dir) const;

	int rowCount(const QModelIndex &parent = {}) const override;
	int columnCount(const QModelIndex &parent = {}) const override;
	QVariant data(const QModelIndex &index, int role) const override;
	QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

signals:
	/// \brief The folder's takes are in the model.
	void loaded();

private:
	std::filesystem::path folder_;
	std::vector<TakeInfo> takes_;
	QFutureWatcher<std::vector<TakeInfo>> watcher_;
	bool again_ = false; ///< Another refresh was asked for while reading.
};

} // namespace timeslice::studio
