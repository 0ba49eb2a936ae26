#pragma once
// Reading options the window asks for (audit 8, issue 6 item 3 "open any supported volume"):
// SEG-Y inline/crossline header bytes and depth axis, and a DICOM folder's series (from
// listDicomSeries) as a list the user picks from.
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

/// One series of a DICOM folder, as offered to the user.
struct DicomSeriesChoice {
  QString uid;    ///< SeriesInstanceUID (what VolumeReadOptions::dicomSeriesUid takes)
  QString label;  ///< "UID 'description' (N files)", or "(N files, M images)" for multi-frame files
};

/// The series of DICOM folder `folder` that can be asked for by UID (listDicomSeries;
/// series without a UID are left out). Throws the reader's typed errors for a missing,
/// empty or corrupt folder.
std::vector<DicomSeriesChoice> dicomSeriesChoices(const QString& folder);

}  // namespace surfwrap::gui
