// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_browser.h"

#include <QCoreApplication>
#include <QDateTime>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLineEdit>
#include <QPushButton>
#include <QScrollArea>
#include <QSplitter>
#include <QVBoxLayout>

namespace timeslice::studio {

TakeBrowser::TakeBrowser(QWidget *parent) : QWidget(parent)
{
	auto *layout = new QVBoxLayout(this);
	auto *top = new QHBoxLayout;
	folder_ = new QLineEdit(this);
	folder_->setReadOnly(true);
	auto *choose = new QPushButton(tr("Folder…"), this);
	auto *refresh = new QPushButton(tr("Refresh"), this);
	auto *open = new QPushButton(tr("Open in viewer"), this);
	auto *importButton = new QPushButton(tr("Import files…"), this);
	importButton->setToolTip(tr("Camcorder or phone videos, one per camera, as a new take "
	                            "(timeslice import)"));
	top->addWidget(folder_, 1);
	top->addWidget(choose);
	top->addWidget(refresh);
	top->addWidget(open);
	top->addWidget(importButton);
	layout->addLayout(top);
	importStatus_ = new QLabel(this);
	importStatus_->setWordWrap(true);
	importStatus_->hide();
	layout->addWidget(importStatus_);
	importProgram_ = QCoreApplication::applicationDirPath() + QStringLiteral("/timeslice");
	connect(importButton, &QPushButton::clicked, this, [this] {
		const QStringList files = QFileDialog::getOpenFileNames(
		        this, tr("Import videos (one per camera, in rig order)"), {},
		        tr("Videos (*.mp4 *.mov *.mkv *.avi *.mts *.m4v);;All files (*)"));
		if (!files.isEmpty())
			importFiles(files, QStringLiteral("import-") +
			                           QDateTime::currentDateTimeUtc().toString(
			                                   QStringLiteral("yyyyMMdd-HHmmss")));
	});
	connect(&import_, &QProcess::finished, this, [this](int code, QProcess::ExitStatus status) {
		const QString output = QString::fromUtf8(import_.readAllStandardError()).trimmed();
		const bool ok = status == QProcess::NormalExit && code == 0;
		importStatus_->setStyleSheet(
		        ok ? QStringLiteral("color: #207020;")
		           : QStringLiteral("color: #c03030; font-weight: bold;"));
		importStatus_->setText(ok ? tr("Imported %1").arg(importTake_)
		                          : tr("Import failed: %1").arg(output));
		model_.refresh();
		emit imported(ok, ok ? importTake_ : output);
	});
	connect(&import_, &QProcess::errorOccurred, this, [this](QProcess::ProcessError error) {
		if (error != QProcess::FailedToStart)
			return;
		const QString message =
		        tr("cannot run %1: %2").arg(importProgram_, import_.errorString());
		importStatus_->setText(tr("Import failed: %1").arg(message));
		emit imported(false, message);
	});

	auto *split = new QSplitter(Qt::Vertical, this);
	view_ = new QTableView(split);
	view_->setModel(&model_);
	view_->setSelectionBehavior(QAbstractItemView::SelectRows);
	view_->setSelectionMode(QAbstractItemView::SingleSelection);
	view_->horizontalHeader()->setStretchLastSection(true);
	view_->verticalHeader()->hide();
	view_->setIconSize(QSize(42, 32));
	split->addWidget(view_);

	auto *detail = new QWidget(split);
	auto *detailLayout = new QVBoxLayout(detail);
	auto *scroll = new QScrollArea(detail);
	scroll->setWidgetResizable(true);
	thumbs_ = new QWidget(scroll);
	thumbsLayout_ = new QHBoxLayout(thumbs_);
	thumbsLayout_->addStretch(1);
	scroll->setWidget(thumbs_);
	scroll->setMinimumHeight(170);
	detailLayout->addWidget(scroll);
	details_ = new QLabel(detail);
	details_->setWordWrap(true);
	details_->setTextInteractionFlags(Qt::TextSelectableByMouse);
	details_->setAlignment(Qt::AlignTop | Qt::AlignLeft);
	detailLayout->addWidget(details_, 1);
	split->addWidget(detail);
	layout->addWidget(split, 1);

	connect(choose, &QPushButton::clicked, this, [this] {
		const QString f =
		        QFileDialog::getExistingDirectory(this, tr("Take folder"), folder_->text());
		if (!f.isEmpty()) {
			setFolder(f.toStdString());
			emit folderChosen(f);
		}
	});
	connect(refresh, &QPushButton::clicked, &model_, &TakeModel::refresh);
	auto openSelected = [this] {
		if (const int row = selectedRow(); row >= 0)
			emit openTake(QString::fromStdString(model_.take(row).dir.string()));
	};
	connect(open, &QPushButton::clicked, this, openSelected);
	connect(view_, &QTableView::doubleClicked, this, openSelected);
	connect(view_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
	        [this](const QModelIndex &current) { showDetails(current.row()); });
	connect(&model_, &TakeModel::loaded, this, [this] {
		view_->resizeColumnsToContents();
		if (model_.rowCount() > 0 && selectedRow() < 0)
			view_->selectRow(model_.rowCount() - 1);
		showDetails(selectedRow());
	});
}

bool TakeBrowser::importFiles(const QStringList &files, const QString &name)
{
	if (importing() || files.isEmpty() || model_.folder().empty())
		return false;
	importTake_ = QString::fromStdString((model_.folder() / name.toStdString()).string());
	QStringList args { QStringLiteral("import") };
	args << files << QStringLiteral("--out") << importTake_ << QStringLiteral("--quiet");
	importStatus_->show();
	importStatus_->setStyleSheet({});
	importStatus_->setText(
	        tr("Importing %n file(s) into %1…", nullptr, files.size()).arg(importTake_));
	import_.start(importProgram_, args);
	return true;
}

void TakeBrowser::setFolder(const std::filesystem::path &folder)
{
	folder_->setText(QString::fromStdString(folder.string()));
	model_.setFolder(folder);
}

bool TakeBrowser::select(const std::filesystem::path &dir)
{
	const int row = model_.rowOf(dir);
	if (row < 0)
		return false;
	view_->selectRow(row);
	showDetails(row);
	return true;
}

int TakeBrowser::selectedRow() const
{
	const QModelIndex current = view_->selectionModel()->currentIndex();
	return current.isValid() ? current.row() : -1;
}

void TakeBrowser::showDetails(int row)
{
	while (QLayoutItem *item = thumbsLayout_->takeAt(0)) {
		delete item->widget();
		delete item;
	}
	if (row < 0 || row >= model_.rowCount()) {
		details_->setText(tr("No take selected."));
		thumbsLayout_->addStretch(1);
		return;
	}
	const TakeInfo &t = model_.take(row);
	if (!t.readable) {
		details_->setText(tr("%1 cannot be read: %2")
		                          .arg(QString::fromStdString(t.dir.string()), t.error));
		thumbsLayout_->addStretch(1);
		return;
	}
	const core::TakeManifest &m = t.manifest;
	for (std::size_t c = 0; c < m.cameras.size(); ++c) {
		auto *box = new QWidget(thumbs_);
		auto *v = new QVBoxLayout(box);
		auto *picture = new QLabel(box);
		if (c < t.thumbnails.size() && !t.thumbnails[c].isNull())
			picture->setPixmap(QPixmap::fromImage(t.thumbnails[c]));
		else
			picture->setText(tr("(no frame)"));
		v->addWidget(picture);
		v->addWidget(new QLabel(QString::fromStdString(m.cameras[c].id), box));
		thumbsLayout_->addWidget(box);
	}
	thumbsLayout_->addStretch(1);
	QString text =
	        tr("<b>%1</b> — %2<br>")
	                .arg(QString::fromStdString(t.dir.filename().string()).toHtmlEscaped(),
	                     QString::fromStdString(m.startTimeUtc));
	if (!m.slate.empty())
		text += tr("Slate: %1%2<br>")
		                .arg(slateText(m.slate).toHtmlEscaped())
		                .arg(m.slate.notes.empty()
		                             ? QString {}
		                             : QStringLiteral(" — ") +
		                                       QString::fromStdString(m.slate.notes)
		                                               .toHtmlEscaped());
	text += tr("Length %1 s, %2 cameras, storage %3, stopped: %4%5<br>")
	                .arg(t.lengthS, 0, 'f', 2)
	                .arg(m.cameras.size())
	                .arg(QString::fromStdString(m.storage))
	                .arg(QString::fromStdString(m.stopReason).toHtmlEscaped())
	                .arg(m.complete ? QString {} : tr(" (incomplete)"));
	text += QStringLiteral(
	        "<table cellspacing=6><tr><th>camera</th><th>size</th><th>frames</th>"
	        "<th>dropped</th><th>device gaps</th><th>state</th></tr>");
	for (const auto &c : m.cameras)
		text += QStringLiteral("<tr><td>%1</td><td>%2x%3 %4 @ %5</td><td>%6</td><td>%7</td>"
		                       "<td>%8</td><td>%9</td></tr>")
		                .arg(QString::fromStdString(c.id).toHtmlEscaped())
		                .arg(c.width)
		                .arg(c.height)
		                .arg(QString::fromStdString(
		                        std::string(core::pixelFormatName(c.format))))
		                .arg(c.rate)
		                .arg(c.frames)
		                .arg(c.dropped)
		                .arg(c.sequenceGaps)
		                .arg(c.lost ? tr("lost") : tr("ok"));
	text += QStringLiteral("</table>");
	details_->setText(text);
}

} // namespace timeslice::studio
