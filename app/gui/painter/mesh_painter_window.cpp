#include "painter/mesh_painter_window.h"

MeshPainterWindow::MeshPainterWindow(const surfwrap::Volume& target, const surfwrap::Classifier& classifier,
                                     QWidget* parent)
    : QMainWindow(parent) {
  (void)target;
  (void)classifier;
  setWindowTitle(tr("Mesh Painter"));
}

MeshPainterWindow::~MeshPainterWindow() = default;
