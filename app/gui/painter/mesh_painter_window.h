#pragma once
// The Mesh Painter window (thesis 3.5.1-3.5.2, C.3): the user paints cells on slices of the
// target volume; "Done" turns the painted cells into the basis mesh (thesis 3.5.1).
// The window only turns events into calls on surfwrap::painter::PainterModel.
#include <QMainWindow>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

class MeshPainterWindow : public QMainWindow {
  Q_OBJECT
public:
  MeshPainterWindow(const surfwrap::Volume& target, const surfwrap::Classifier& classifier,
                    QWidget* parent = nullptr);
  ~MeshPainterWindow() override;

signals:
  /// Emitted on "Done" with the basis mesh in the target's index space and the cell size
  /// (mesh resolution) it was built with. Never emitted for empty paint.
  void basisMeshReady(const surfwrap::TriMesh& mesh, int cellSize);
};
