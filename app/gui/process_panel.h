#pragma once
// The Properties Inspector of the Surface Wrapping / Surface Draping process (thesis C.3,
// Table C.1; C.4, Table C.2). It only holds widgets and turns them into DeformParams and
// a Classifier; the main window performs the actions it signals. Child widgets carry
// object names (e.g. "elasticity", "stepsSlider") so tests can find them.
#include <optional>
#include <vector>

#include <QWidget>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/histogram.h"
#include "surfwrap/deform/params.h"
#include "surfwrap/deform/wrap_session.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QSlider;
class QSpinBox;
class QGroupBox;

namespace surfwrap::gui {

class HistogramPlot;
class StepPlot;

enum class ProcessMode { Wrapping, Draping };

class ProcessPanel : public QWidget {
  Q_OBJECT
public:
  explicit ProcessPanel(QWidget* parent = nullptr);

  ProcessMode mode() const { return mode_; }
  /// Switches labels and (when `applyDefaults`) the defaults between Table C.1 and C.2.
  void setMode(ProcessMode mode, bool applyDefaults = true);

  /// The run's parameters. Draping always runs with expand = true: the initial surface is
  /// wound to face the drape direction (orientForDraping), as in `surfwrap drape`.
  DeformParams params() const;
  /// Sets every control from `p`; in draping mode `p.expand` is ignored (see raiseMesh).
  void setParams(const DeformParams& p);
  /// Draping only: the "Raise Mesh" checkbox (C.4), the drape moves up (normals up).
  bool raiseMesh() const;
  void setRaiseMesh(bool raise);

  /// Throws ValueError for an inverted range.
  Classifier classifier() const;
  void setTargetRanges(TargetRange first, std::optional<TargetRange> second);
  /// Sets the histogram and the spin box limits to the volume's value range.
  void setHistogram(const Histogram& h);

  /// Enables Run when a basis mesh (bounding mesh / initial surface) is available.
  void setBasisAvailable(bool available, const QString& description);
  /// While running: Run and the parameters disabled, Cancel enabled, progress shown.
  void setRunning(bool running);
  bool running() const { return running_; }
  void setProgress(double fraction, const QString& stage);

  /// After Run: enables the steps slider, spin box and Tighten Mesh over 0..count-1.
  void setSteps(int count, int current, std::vector<StepStats> stats);
  /// Back to the state before any Run (new basis or target): slider and Tighten disabled.
  void clearSteps();
  int currentStep() const;
  /// Moves the slider (emits stepChanged once if the value changes).
  void setCurrentStep(int step);
  int stepCount() const { return stepCount_; }

  HistogramPlot* histogramPlot() const { return histogram_; }
  /// Surface Draping's "Set Target Voxel Range" window (C.4.1): the histogram and the
  /// range(s) in a separate, non-modal window; OK applies them.
  QWidget* openRangeWindow();
  StepPlot* stepPlot() const { return stepPlot_; }

signals:
  void modeChanged(surfwrap::gui::ProcessMode mode);
  void paintRequested();
  void basisFromBoxRequested();
  void runRequested();
  void cancelRequested();
  void stepChanged(int step);
  void tightenRequested();
  void parametersChanged();
  void rangesChanged();

private:
  void updateEnabled();
  void updateRangePreview();

  ProcessMode mode_ = ProcessMode::Wrapping;
  bool running_ = false;
  bool basisAvailable_ = false;
  int stepCount_ = 0;

  QComboBox* processCombo_;
  QPushButton* paintButton_;
  QPushButton* boxButton_;
  QLabel* basisLabel_;
  QDoubleSpinBox* range1Lo_;
  QDoubleSpinBox* range1Hi_;
  QCheckBox* range2Enabled_;
  QDoubleSpinBox* range2Lo_;
  QDoubleSpinBox* range2Hi_;
  HistogramPlot* histogram_;
  QGroupBox* paramsBox_;
  QCheckBox* expand_;
  QDoubleSpinBox* permeability_;
  QDoubleSpinBox* elasticity_;
  QComboBox* constraint_;
  QDoubleSpinBox* zScale_;
  QCheckBox* solidBoundary_;
  QCheckBox* preventIntersections_;
  QCheckBox* localGuardRadius_;
  QCheckBox* preventFolding_;
  QComboBox* snapUp_;
  QComboBox* snapDown_;
  QDoubleSpinBox* snapFwd_;
  QDoubleSpinBox* snapBwd_;
  QSpinBox* maxSteps_;
  QPushButton* runButton_;
  QPushButton* cancelButton_;
  QProgressBar* progress_;
  StepPlot* stepPlot_;
  QLabel* stepsLabel_;
  QSlider* stepsSlider_;
  QSpinBox* stepsSpin_;
  QPushButton* tightenButton_;
};

}  // namespace surfwrap::gui
