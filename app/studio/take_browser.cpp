// SPDX-License-Identifier: Apache-2.0
// Copyright (C) 2026 The Timeslice authors
#include "take_browser.h"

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
	top->addWidget(folder_, 1);
	top->addWidget(choose);
	top->addWidget(refresh);
	top->addWidget(open);
	layout->addLayout(top);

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
