#pragma once
// The Mesh Painter window (thesis 3.5.1-3.5.2, C.3): the user paints cells on slices of the
// target volume; "Done" turns the painted cells into the basis mesh (thesis 3.5.1).
// The window only turns events into calls on surfwrap::painter::PainterModel.
#include <QMainWindow>

#include <functional>
#include <memory>
#include <vector>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

namespace surfwrap::painter {
class PainterModel;
}
class QAction;
class QCheckBox;
class QComboBox;
class QLabel;
class QLineEdit;
class QScrollArea;
class QToolButton;
class HistogramPalette;
class RangeSlider;
class SliceView;

class MeshPainterWindow : public QMainWindow {
  Q_OBJECT
public:
  MeshPainterWindow(const surfwrap::Volume& target, const surfwrap::Classifier& classifier,
                    QWidget* parent = nullptr);
  ~MeshPainterWindow() override;

  /// Offers another loaded volume in the Display Volume menu (C.3.3.2). Only volumes with the
  /// target's dimensions are accepted; otherwise returns false and says why in the status bar.
  bool addDisplayVolume(const QString& name, const surfwrap::Volume& volume);

  /// Colormap of the display volume by menu index (painter_gui::colormapNames()); the main
  /// window passes the 3D display's colormap here so both start alike (C.3.3.2).
  void setColormap(int index);

  /// Sets the mesh resolution (C.3.3.1). If paint exists, asks the confirm handler first
  /// because the paint is erased; returns false if the user declined or C is invalid.
  bool changeResolution(int cellSize);
  /// Replaces the yes/no question shown before destructive actions (tests answer it).
  void setConfirmHandler(std::function<bool(const QString&)> handler) { confirm_ = std::move(handler); }

  /// Builds the basis mesh and emits basisMeshReady ("Done"). With nothing painted it shows
  /// a message, emits nothing and keeps the paint; returns whether a mesh was emitted.
  bool finish();

  // ---- access for the main window and tests ----
  surfwrap::painter::PainterModel& model() { return *model_; }
  SliceView* sliceView() const { return view_; }
  RangeSlider* rangeSlider() const { return slider_; }
  QWidget* controlPanel() const;
  HistogramPalette* targetHistogram() const { return targetHist_; }
  HistogramPalette* displayHistogram() const { return displayHist_; }
  QWidget* targetHistogramWindow() const { return targetHistWindow_; }
  QComboBox* displayVolumeMenu() const { return volumeCombo_; }
  QComboBox* orientationMenu() const { return orientationCombo_; }
  QComboBox* brushSizeMenu() const { return brushCombo_; }
  QString lastMessage() const { return lastMessage_; }

signals:
  /// Emitted on "Done" with the basis mesh in the target's index space and the cell size
  /// (mesh resolution) it was built with. Never emitted for empty paint.
  void basisMeshReady(const surfwrap::TriMesh& mesh, int cellSize);

protected:
  void showEvent(QShowEvent*) override;
  void closeEvent(QCloseEvent*) override;

private:
  void buildToolbar();
  QWidget* buildControlPanel();
  void onModelChanged(std::uint32_t flags);
  void applyTargetText();
  void showTargetText();
  void say(const QString& text);
  void updateResolutionLabel();
  void openResolutionDialog();
  void openScaleDialog();
  void chooseColor(int which);
  void refreshBrushMenu();

  surfwrap::Volume target_;
  std::unique_ptr<surfwrap::painter::PainterModel> model_;
  int listenerId_ = 0;
  std::vector<surfwrap::Volume> displayVolumes_;  // index 0 = the target

  SliceView* view_ = nullptr;
  RangeSlider* slider_ = nullptr;
  QScrollArea* panel_ = nullptr;
  HistogramPalette* targetHist_ = nullptr;
  HistogramPalette* displayHist_ = nullptr;
  QWidget* targetHistWindow_ = nullptr;
  QWidget* displayHistWindow_ = nullptr;
  QLineEdit* lo1_ = nullptr;
  QLineEdit* hi1_ = nullptr;
  QLineEdit* lo2_ = nullptr;
  QLineEdit* hi2_ = nullptr;
  QCheckBox* second_ = nullptr;
  QLabel* resolutionLabel_ = nullptr;
  QComboBox* volumeCombo_ = nullptr;
  QComboBox* colormapCombo_ = nullptr;
  QComboBox* orientationCombo_ = nullptr;
  QComboBox* brushCombo_ = nullptr;
  QCheckBox* onionBox_ = nullptr;
  QCheckBox* flashBox_ = nullptr;
  QToolButton* paintColorButton_ = nullptr;
  QToolButton* targetColorButton_ = nullptr;
  QToolButton* target2ColorButton_ = nullptr;
  QAction* brushAction_ = nullptr;
  QAction* eraserAction_ = nullptr;
  QAction* fillAction_ = nullptr;
  QAction* undoAction_ = nullptr;
  QAction* redoAction_ = nullptr;
  QAction* flashAction_ = nullptr;
  bool shownOnce_ = false;
  QString lastMessage_;
  std::function<bool(const QString&)> confirm_;
};
