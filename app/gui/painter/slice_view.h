#pragma once
// The Mesh Painter's Slice Display (thesis 3.5.1, 3.5.2.2, C.3.1.2, C.3.2): draws the current
// slice of the display volume with a colormap and clip range, target voxels highlighted,
// the painted cells as a translucent overlay and the onion skin; shows the four in-range
// cues; turns mouse and key events into PainterModel calls (dab / floodFill / strokes).
// It holds view state only (zoom, pan, colours, tool); paint state lives in the model.
#include <QColor>
#include <QImage>
#include <QTimer>
#include <QWidget>

#include <array>
#include <cstdint>
#include <vector>

#include "painter/colormap.h"
#include "surfwrap/painter/painter_model.h"

class QToolButton;

enum class PainterTool { Brush, Eraser, FloodFill };

class SliceView : public QWidget {
  Q_OBJECT
public:
  explicit SliceView(surfwrap::painter::PainterModel& model, QWidget* parent = nullptr);
  ~SliceView() override;

  // ---- tool state (C.3.2) ----
  PainterTool tool() const { return tool_; }
  /// The tool a click would use now: Shift swaps brush and eraser while held.
  PainterTool effectiveTool() const;
  /// Brush (and eraser) radius in voxels of the slice.
  double brushRadius() const { return brushRadius_; }
  bool holdToPaint() const { return holdToPaint_; }
  bool panMode() const { return spaceHeld_; }
  bool painting() const { return model_.inStroke(); }

  // ---- appearance (C.3.3.2, C.3.3.3) ----
  void setColormap(painter_gui::Colormap map);
  painter_gui::Colormap colormap() const { return colormap_; }
  void setClipRange(double lo, double hi);
  double clipLow() const { return clipLo_; }
  double clipHigh() const { return clipHi_; }
  void setPaintColor(const QColor& c);
  QColor paintColor() const { return paintColor_; }
  void setTargetColor(const QColor& c);
  QColor targetColor() const { return targetColor_; }
  void setSecondTargetColor(const QColor& c);
  QColor secondTargetColor() const { return target2Color_; }
  void setOnionSkin(bool on);
  bool onionSkin() const { return onion_; }
  void setFlashPaint(bool on);
  bool flashPaint() const { return flash_; }
  /// Multipliers of the on-screen size of index axes i, j, k (Set Scale, C.3.3.2).
  void setAxisScale(const std::array<double, 3>& scale);
  const std::array<double, 3>& axisScale() const { return axisScale_; }

  // ---- view ----
  double zoom() const { return zoom_; }
  /// Fits the slice to the widget.
  void fitToView();
  /// Slice coordinates (u, v) under a widget point, and back.
  QPointF toSlice(const QPointF& widgetPos) const;
  QPointF toWidget(const QPointF& slicePos) const;
  /// Effective cursor shape hint for tests: "brush", "eraser", "bucket", "hand", "stop".
  QString cursorKind() const { return cursorKind_; }
  /// The composited slice image (voxel resolution) as last drawn.
  const QImage& sliceImage() const { return composite_; }
  QToolButton* maximizeButton() const { return maxButton_; }

  // ---- timing of the last stroke (the "feel" measurement) ----
  struct Timing {
    double dabSeconds = 0.0;     ///< total time in model dab calls
    std::int64_t dabs = 0;
    double renderSeconds = 0.0;  ///< total time in paintEvent
    std::int64_t renders = 0;
  };
  const Timing& timing() const { return timing_; }
  void resetTiming() { timing_ = {}; }

public slots:
  void setTool(PainterTool tool);
  void setBrushRadius(double radiusVoxels);
  /// [ and ]: one step down or up the brush size list.
  void stepBrushSize(int dir);
  void setHoldToPaint(bool on);
  /// Called when the model changed (the window forwards the model's listener).
  void modelChanged(std::uint32_t flags);

signals:
  void toolChanged(PainterTool tool);
  void brushRadiusChanged(double radiusVoxels);
  void maximizeToggled(bool maximized);
  /// Arrow keys in the view step the current slice.
  void sliceStepRequested(int dir);
  /// One-line feedback for the status bar (e.g. why a flood fill was refused).
  void message(const QString& text);
  void strokeFinished();

protected:
  void paintEvent(QPaintEvent*) override;
  void resizeEvent(QResizeEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void wheelEvent(QWheelEvent*) override;
  void keyPressEvent(QKeyEvent*) override;
  void keyReleaseEvent(QKeyEvent*) override;
  void enterEvent(QEnterEvent*) override;
  void leaveEvent(QEvent*) override;
  void focusOutEvent(QFocusEvent*) override;

private:
  void rebuildBase();
  void rebuildTargets();
  void rebuildPaint();
  void composite();
  void updateCursor();
  void dabAt(const QPointF& widgetPos);
  void startStroke(const QPointF& widgetPos);
  void finishStroke();
  double pixelsPerVoxelU() const;
  double pixelsPerVoxelV() const;

  surfwrap::painter::PainterModel& model_;
  PainterTool tool_ = PainterTool::Brush;
  double brushRadius_ = 8.0;
  bool holdToPaint_ = true;
  bool spaceHeld_ = false;
  bool shiftHeld_ = false;
  bool panning_ = false;
  QPointF panStart_;
  QPointF panOffsetStart_;
  bool fitPending_ = true;
  surfwrap::painter::Orientation shownOrientation_ = surfwrap::painter::Orientation::Time;

  painter_gui::Colormap colormap_ = painter_gui::Colormap::Greyscale;
  painter_gui::Lut lut_{};
  double clipLo_ = 0.0, clipHi_ = 1.0;
  QColor paintColor_{0, 200, 255};
  QColor targetColor_{255, 0, 0};
  QColor target2Color_{255, 220, 0};
  bool onion_ = false;
  bool flash_ = false;
  bool flashOn_ = true;
  QTimer flashTimer_;
  std::array<double, 3> axisScale_{1.0, 1.0, 1.0};

  double zoom_ = 1.0;
  QPointF offset_{0, 0};  // widget position of slice coordinate (-0.5, -0.5), the slice's corner

  // Cached layers at voxel resolution.
  QImage base_;           // colormapped display slice (RGB32)
  surfwrap::painter::SliceMask targets_;
  surfwrap::painter::SliceMask paint_;
  QImage composite_;      // base + onion + targets + paint (ARGB32 premultiplied)
  bool baseDirty_ = true, targetsDirty_ = true, paintDirty_ = true, compositeDirty_ = true;

  QString cursorKind_;
  QToolButton* maxButton_ = nullptr;
  Timing timing_;
};
