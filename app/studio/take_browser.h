// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
//
// The take browser page: the takes of a folder (TakeModel) and, for the
// selected one, a thumbnail per camera, its statistics and slate.
#pragma once

#include <filesystem>

#include <QLabel>
#include <QProcess>
#include <QTableView>
#include <QWidget>

#include "take_model.h"

class QLineEdit;
class QHBoxLayout;

namespace timeslice::studio {

/// \brief Lists and describes takes.
class TakeBrowser : public QWidget
{
	Q_OBJECT
public:
	explicit TakeBrowser(QWidget *parent = nullptr);

	void setFolder(const std::filesystem::path &folder);
	TakeModel &model() { return model_; }
	QTableView &view() { return *view_; }
	/// \brief Selects the take in \p dir (once listed); false if not listed.
	bool select(const std::filesystem::path &dir);
	/// \brief The selected take's row, or -1.
	int selectedRow() const;
	/// \brief The description of the selected take.
	QString detailText() const { return details_->text(); }

	/// \brief The `timeslice` program that imports footage (default: the
	/// one beside this program).
	void setImportProgram(const QString &program) { importProgram_ = program; }
	/// \brief Imports video \p files (one per camera) as the new take
	/// \p name of the folder, through `timeslice import` in its own process;
	/// imported() follows.
	/// \return false when an import is running already or nothing is given.
	bool importFiles(const QStringList &files, const QString &name);
	bool importing() const { return import_.state() != QProcess::NotRunning; }

signals:
	/// \brief The take in \p dir is to be opened in the viewer.
	void openTake(const QString &dir);
	/// \brief The user chose another take folder.
	void folderChosen(const QString &folder);
	/// \brief An import ended: the take folder, or the program's message.
	void imported(bool ok, const QString &takeOrMessage);

private:
	void showDetails(int row);

	TakeModel model_;
	QLineEdit *folder_;
	QTableView *view_;
	QLabel *details_;
	QWidget *thumbs_;
	QHBoxLayout *thumbsLayout_;
	QLabel *importStatus_;
	QProcess import_;
	QString importProgram_;
	QString importTake_;
};

} // namespace timeslice::studio
