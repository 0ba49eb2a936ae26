#pragma once
// Reading options the window asks for (audit 8, issue 6 item 3 "open any supported volume"):
// SEG-Y inline/crossline header bytes and depth axis, and the parsing of a DICOM folder's
// "several series" refusal into a list the user picks from.
#include <QDialog>
#include <QStringList>

#include "surfwrap/io/volume_io.h"

class QCheckBox;
class QSpinBox;

namespace surfwrap::gui {

/// File > Open SEG-Y with Options...: the trace header bytes of the inline and crossline
/// numbers (defaults 189 / 193, SEG-Y rev1) and whether the vertical axis is depth.
class SegyOptionsDialog : public QDialog {
  Q_OBJECT
public:
  explicit SegyOptionsDialog(const VolumeReadOptions& start = {}, QWidget* parent = nullptr);
  VolumeReadOptions options() const;

private:
  VolumeReadOptions base_;
  QSpinBox* inlineByte_;
  QSpinBox* crosslineByte_;
  QCheckBox* depth_;
};

/// One series of a DICOM folder as the reader names it when it refuses to guess.
struct DicomSeriesChoice {
  QString uid;    ///< SeriesInstanceUID (what VolumeReadOptions::dicomSeriesUid takes)
  QString label;  ///< "UID 'description' (N files)", shown to the user
};

/// The series listed in the reader's "holds N series, choose one by its UID: A 'd' (n
/// files); B ..." message; empty when `message` is not that refusal.
std::vector<DicomSeriesChoice> dicomSeriesInMessage(const QString& message);

}  // namespace surfwrap::gui
