#pragma once
// The VTK 3D Display (thesis C.1, pane 4). A native Qt6 child window hosts a plain
// vtkRenderWindow: Debian's QVTKOpenGLNativeWidget is built for Qt5, and the
// QOpenGLWidget bridge renders black under Xvfb, so we embed by window id and forward
// Qt input to a vtkGenericRenderWindowInteractor. All VTK types stay in scene_view.cpp.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <QColor>
#include <QImage>
#include <QWidget>

#include <glm/glm.hpp>

#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"

namespace surfwrap::gui {

enum class Colormap { Gray, Seismic, Hot };

class SceneView : public QWidget {
  Q_OBJECT
public:
  explicit SceneView(QWidget* parent = nullptr);
  ~SceneView() override;

  // --- volume slices (one volume shown at a time) ---
  /// Shows three orthogonal slices of `volume` (shares its voxels; no copy), placed in
  /// world space by the volume's indexToWorld. An empty volume removes the slices.
  void setVolume(const Volume& volume);
  /// Slice index along axis 0 (i), 1 (j), 2 (k); clamped to the volume.
  void setSliceIndex(int axis, int index);
  int sliceIndex(int axis) const;
  void setSliceVisible(int axis, bool visible);
  void setSlicesVisible(bool visible);
  /// Colour map over the clip range [lo, hi]; values outside clamp to the end colours.
  void setColormap(Colormap map, double lo, double hi);

  // --- meshes (index-space positions; the actor's user matrix maps to world) ---
  int addMesh(const TriMesh& mesh, const glm::dmat4& indexToWorld, QColor color);
  void removeMesh(int id);
  /// Replaces the positions (same vertex count) without rebuilding the topology: the
  /// steps slider path (positionsAt -> vtkPoints -> Modified -> render).
  void setMeshPositions(int id, const std::vector<glm::vec3>& positions);
  void setMeshColor(int id, QColor color);
  void setMeshVisible(int id, bool visible);
  void setMeshWireframe(int id, bool wireframe);
  /// Whether the mesh is drawn as wireframe (what VTK holds; false for an unknown id).
  bool meshWireframe(int id) const;
  /// 0 (invisible) .. 1 (opaque, default): see slices and other meshes through a mesh.
  void setMeshOpacity(int id, double opacity);
  double meshOpacity(int id) const;
  /// Specular highlighting 0 (matte) .. 1 (glossy); default 0.2 (thesis C.1 display options).
  void setMeshSpecular(int id, double specular);
  double meshSpecular(int id) const;
  /// Per-vertex RGB colours (3 bytes per vertex); empty = the mesh's solid colour.
  void setMeshVertexColors(int id, const std::vector<std::uint8_t>& rgb);
  /// Per-vertex scalars through a rainbow colour map over [lo, hi] with a colour bar
  /// titled `title`; empty clears them and hides the bar.
  void setMeshScalars(int id, const std::vector<float>& values, double lo, double hi, const std::string& title);
  /// Triangles drawn on top in blue (Show Intersections, C.6.1); empty clears.
  void setMeshHighlightedTriangles(int id, const std::vector<std::uint32_t>& triangles);
  /// The positions the VTK poly data currently holds, in index space (tests).
  std::vector<glm::vec3> meshPointsForTest(int id) const;
  /// Number of triangles drawn in the Show Intersections highlight (tests).
  std::size_t highlightedTrianglesForTest(int id) const;

  void resetCamera();
  /// Seismic: k (time/depth) points down on screen; medical: z points up.
  void setSeismicCamera(bool seismic);
  void setAxesVisible(bool visible);
  /// Renders now (synchronously) and returns the frame.
  QImage renderToImage();
  void renderNow();
  /// Background colour of the 3D view (tests compare pixels against it).
  QColor background() const { return QColor(38, 42, 52); }
  /// Pixel position in this widget of a world point, or (-1,-1) if behind the camera.
  QPoint projectWorld(const glm::dvec3& world);

  /// Times the next rendered frame from now; emits frameRendered(ms) after it has finished
  /// on the GPU (glFinish), i.e. "slider change to rendered frame".
  void requestTimedFrame();

  QPaintEngine* paintEngine() const override { return nullptr; }

signals:
  void frameRendered(double milliseconds);
  /// The W / S keys switched every mesh to wireframe / surface (the owner keeps its
  /// per-mesh flags and the Wireframe checkbox in step).
  void allMeshesWireframeChanged(bool wireframe);

protected:
  void paintEvent(QPaintEvent* e) override;
  void resizeEvent(QResizeEvent* e) override;
  void showEvent(QShowEvent* e) override;
  void mousePressEvent(QMouseEvent* e) override;
  void mouseReleaseEvent(QMouseEvent* e) override;
  void mouseMoveEvent(QMouseEvent* e) override;
  void wheelEvent(QWheelEvent* e) override;
  void keyPressEvent(QKeyEvent* e) override;
  void enterEvent(QEnterEvent* e) override;
  void leaveEvent(QEvent* e) override;

private:
  struct Impl;
  std::unique_ptr<Impl> d_;
  void ensureInitialized();
};

}  // namespace surfwrap::gui
