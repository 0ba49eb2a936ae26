#include "read_options_dialog.h"

#include <QCheckBox>
#include <QDialogButtonBox>
#include <QFormLayout>
#include <QLabel>
#include <QSpinBox>

#include "surfwrap/io/dicom_series.h"

namespace surfwrap::gui {

SegyOptionsDialog::SegyOptionsDialog(const VolumeReadOptions& start, QWidget* parent) : QDialog(parent), base_(start) {
  setWindowTitle("Open SEG-Y with Options");
  auto* form = new QFormLayout(this);
  auto* hint = new QLabel("Trace header byte positions (1-based, 4-byte fields) of the inline and crossline "
                          "numbers. SEG-Y rev1 puts them at 189 and 193; many older files use others "
                          "(e.g. 9 and 21, or 17 and 13).");
  hint->setWordWrap(true);
  form->addRow(hint);
  // 237 is the last start of a 4-byte field in the 240-byte header; the reader checks the rest.
  inlineByte_ = new QSpinBox;
  inlineByte_->setObjectName("inlineByte");
  inlineByte_->setRange(1, 237);
  inlineByte_->setValue(start.inlineByte);
  form->addRow("Inline byte", inlineByte_);
  crosslineByte_ = new QSpinBox;
  crosslineByte_->setObjectName("crosslineByte");
  crosslineByte_->setRange(1, 237);
  crosslineByte_->setValue(start.crosslineByte);
  form->addRow("Crossline byte", crosslineByte_);
  depth_ = new QCheckBox("Vertical axis is depth (m or ft), not time (ms)");
  depth_->setObjectName("segyDepth");
  depth_->setChecked(start.segyDepth);
  form->addRow(depth_);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  connect(buttons, &QDialogButtonBox::accepted, this, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  form->addRow(buttons);
}

VolumeReadOptions SegyOptionsDialog::options() const {
  VolumeReadOptions o = base_;
  o.inlineByte = inlineByte_->value();
  o.crosslineByte = crosslineByte_->value();
  o.segyDepth = depth_->isChecked();
  return o;
}

std::vector<DicomSeriesChoice> dicomSeriesChoices(const QString& folder) {
  std::vector<DicomSeriesChoice> out;
  for (const DicomSeriesInfo& s : listDicomSeries(folder.toStdString())) {
    if (s.uid.empty()) continue;  // the reader cannot be asked for a series without a UID
    QString label = QString("%1 '%2' (%3 files").arg(QString::fromStdString(s.uid), QString::fromStdString(s.description)).arg(s.files);
    if (s.images != s.files) label += QString(", %1 images").arg(s.images);
    out.push_back({QString::fromStdString(s.uid), label + ")"});
  }
  return out;
}

}  // namespace surfwrap::gui
