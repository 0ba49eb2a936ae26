#include "scene_view.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include <QElapsedTimer>
#include <QMouseEvent>
#include <QWheelEvent>

#include <vtkActor.h>
#include <vtkAxesActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCommand.h>
#include <vtkFloatArray.h>
#include <vtkGenericRenderWindowInteractor.h>
#include <vtkIdTypeArray.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapper3D.h>
#include <vtkImageProperty.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkLookupTable.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOrientationMarkerWidget.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkShortArray.h>
#include <vtkSignedCharArray.h>
#include <vtkSmartPointer.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnsignedShortArray.h>
#include <vtkWindowToImageFilter.h>

namespace surfwrap::gui {
namespace {

vtkSmartPointer<vtkMatrix4x4> toVtk(const glm::dmat4& m) {
  auto out = vtkSmartPointer<vtkMatrix4x4>::New();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out->SetElement(r, c, m[c][r]);  // glm is column-major
  return out;
}

// Wraps the volume's voxels in a VTK array without copying; `keep` holds the memory.
vtkSmartPointer<vtkDataArray> wrapVoxels(const Volume& v) {
  auto n = vtkIdType(v.voxelCount());
  void* p = const_cast<std::byte*>(v.bytes());
  auto wrap = [&](auto arr, auto* typed) {
    arr->SetArray(typed, n, 1);  // 1 = VTK must not free it
    return vtkSmartPointer<vtkDataArray>::Take(arr);  // New() gave one reference: adopt it (LSan)
  };
  switch (v.type()) {
    case VoxelType::UInt8: return wrap(vtkUnsignedCharArray::New(), static_cast<unsigned char*>(p));
    case VoxelType::Int8: return wrap(vtkSignedCharArray::New(), static_cast<signed char*>(p));
    case VoxelType::Int16: return wrap(vtkShortArray::New(), static_cast<short*>(p));
    case VoxelType::UInt16: return wrap(vtkUnsignedShortArray::New(), static_cast<unsigned short*>(p));
    case VoxelType::Float32: break;
  }
  return wrap(vtkFloatArray::New(), static_cast<float*>(p));
}

struct MeshEntry {
  vtkSmartPointer<vtkPolyData> poly;
  vtkSmartPointer<vtkActor> actor;
  vtkSmartPointer<vtkPolyData> highlightPoly;  // intersecting triangles, sharing poly's points
  vtkSmartPointer<vtkActor> highlightActor;
  vtkSmartPointer<vtkLookupTable> lut;
};

}  // namespace

struct SceneView::Impl {
  vtkNew<vtkRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkGenericRenderWindowInteractor> interactor;
  vtkNew<vtkInteractorStyleTrackballCamera> style;
  vtkNew<vtkAxesActor> axes;
  vtkNew<vtkOrientationMarkerWidget> marker;
  vtkNew<vtkScalarBarActor> scalarBar;
  bool initialized = false;
  QElapsedTimer frameTimer;
  bool timing = false;
  bool axesWanted = true;
  bool seismicCamera = true;
  // True from a camera reset until the user rotates, pans or zooms: while true, a resize
  // re-fits the scene, so the first layout (or a dock resize) never leaves the volume cut off.
  bool cameraAuto = true;

  Volume volume;  // shares voxels with the caller's volume
  vtkSmartPointer<vtkImageData> image;
  vtkNew<vtkLookupTable> sliceLut;
  std::array<vtkSmartPointer<vtkImageActor>, 3> slices;
  std::array<int, 3> sliceIndex{0, 0, 0};
  std::array<bool, 3> sliceVisible{true, true, true};
  bool slicesVisible = true;

  std::map<int, MeshEntry> meshes;
  int nextId = 1;

  void updateSliceExtent(int axis) {
    if (!image || !slices[axis]) return;
    int ext[6] = {0, int(volume.nx()) - 1, 0, int(volume.ny()) - 1, 0, int(volume.nz()) - 1};
    ext[2 * axis] = ext[2 * axis + 1] = sliceIndex[axis];
    slices[axis]->SetDisplayExtent(ext);
    slices[axis]->SetVisibility(slicesVisible && sliceVisible[axis]);
  }
};

SceneView::SceneView(QWidget* parent) : QWidget(parent), d_(std::make_unique<Impl>()) {
  setAttribute(Qt::WA_NativeWindow);
  setAttribute(Qt::WA_PaintOnScreen);
  setAttribute(Qt::WA_NoSystemBackground);
  setAttribute(Qt::WA_OpaquePaintEvent);
  setMouseTracking(true);
  setFocusPolicy(Qt::StrongFocus);
  setMinimumSize(200, 200);

  QColor bg = background();
  d_->renderer->SetBackground(bg.redF(), bg.greenF(), bg.blueF());
  d_->window->AddRenderer(d_->renderer);
  d_->window->SetMultiSamples(0);
  d_->interactor->SetRenderWindow(d_->window);
  d_->interactor->SetInteractorStyle(d_->style);
  // The Qt event loop drives rendering; the generic interactor only turns events into camera motion.
  d_->interactor->EnableRenderOn();

  d_->scalarBar->SetNumberOfLabels(5);
  d_->scalarBar->SetWidth(0.12);
  d_->scalarBar->SetHeight(0.5);
  d_->scalarBar->SetPosition(0.9, 0.25);
  d_->scalarBar->SetUnconstrainedFontSize(true);
  d_->scalarBar->SetLabelFormat("%.4g");
  d_->scalarBar->SetPosition(0.86, 0.25);
  d_->scalarBar->SetBarRatio(0.25);
  d_->scalarBar->GetTitleTextProperty()->SetFontSize(14);
  d_->scalarBar->GetTitleTextProperty()->SetItalic(false);
  d_->scalarBar->GetLabelTextProperty()->SetFontSize(13);
  d_->scalarBar->GetLabelTextProperty()->SetItalic(false);
  d_->scalarBar->SetVisibility(false);
  d_->renderer->AddActor2D(d_->scalarBar);
  setColormap(Colormap::Gray, 0.0, 1.0);
}

SceneView::~SceneView() {
  if (d_->initialized) d_->marker->SetEnabled(0);
  d_->window->Finalize();
}

void SceneView::ensureInitialized() {
  if (d_->initialized) return;
  d_->window->SetWindowId(reinterpret_cast<void*>(winId()));
  const double dpr = devicePixelRatioF();
  d_->window->SetSize(std::max(1, int(width() * dpr)), std::max(1, int(height() * dpr)));
  d_->interactor->Initialize();
  d_->interactor->SetSize(d_->window->GetSize());
  d_->marker->SetOrientationMarker(d_->axes);
  d_->marker->SetInteractor(d_->interactor);
  d_->marker->SetViewport(0.0, 0.0, 0.18, 0.18);
  d_->marker->SetEnabled(d_->axesWanted ? 1 : 0);
  d_->marker->InteractiveOff();
  d_->initialized = true;
}

void SceneView::showEvent(QShowEvent* e) {
  QWidget::showEvent(e);
  ensureInitialized();
}

void SceneView::paintEvent(QPaintEvent*) {
  if (!isVisible()) return;
  ensureInitialized();
  d_->window->Render();
  if (d_->timing) {
    d_->window->WaitForCompletion();
    d_->timing = false;
    emit frameRendered(double(d_->frameTimer.nsecsElapsed()) / 1e6);
  }
}

void SceneView::requestTimedFrame() {
  d_->frameTimer.start();
  d_->timing = true;
  update();
}

void SceneView::resizeEvent(QResizeEvent* e) {
  QWidget::resizeEvent(e);
  const double dpr = devicePixelRatioF();
  int w = std::max(1, int(width() * dpr)), h = std::max(1, int(height() * dpr));
  d_->window->SetSize(w, h);
  d_->interactor->SetSize(w, h);
  d_->interactor->InvokeEvent(vtkCommand::ConfigureEvent);
  // The camera was fitted for the old aspect ratio (e.g. before the window's first layout).
  if (d_->cameraAuto) resetCamera();
  update();
}

void SceneView::renderNow() {
  if (!isVisible()) return;
  ensureInitialized();
  d_->window->Render();
}

// ---- input forwarding (Qt -> VTK) ----
namespace {
void setInfo(vtkRenderWindowInteractor* iren, QWidget* w, QPointF pos, Qt::KeyboardModifiers mods, int repeat = 0) {
  const double dpr = w->devicePixelRatioF();
  iren->SetEventInformationFlipY(int(pos.x() * dpr), int(pos.y() * dpr), (mods & Qt::ControlModifier) ? 1 : 0,
                                 (mods & Qt::ShiftModifier) ? 1 : 0, 0, repeat);
  iren->SetAltKey((mods & Qt::AltModifier) ? 1 : 0);
}
}  // namespace

void SceneView::mousePressEvent(QMouseEvent* e) {
  ensureInitialized();
  d_->cameraAuto = false;  // the user takes over the camera
  setFocus();
  setInfo(d_->interactor, this, e->position(), e->modifiers(), e->type() == QEvent::MouseButtonDblClick ? 1 : 0);
  switch (e->button()) {
    case Qt::LeftButton: d_->interactor->InvokeEvent(vtkCommand::LeftButtonPressEvent); break;
    case Qt::MiddleButton: d_->interactor->InvokeEvent(vtkCommand::MiddleButtonPressEvent); break;
    case Qt::RightButton: d_->interactor->InvokeEvent(vtkCommand::RightButtonPressEvent); break;
    default: break;
  }
}

void SceneView::mouseReleaseEvent(QMouseEvent* e) {
  setInfo(d_->interactor, this, e->position(), e->modifiers());
  switch (e->button()) {
    case Qt::LeftButton: d_->interactor->InvokeEvent(vtkCommand::LeftButtonReleaseEvent); break;
    case Qt::MiddleButton: d_->interactor->InvokeEvent(vtkCommand::MiddleButtonReleaseEvent); break;
    case Qt::RightButton: d_->interactor->InvokeEvent(vtkCommand::RightButtonReleaseEvent); break;
    default: break;
  }
}

void SceneView::mouseMoveEvent(QMouseEvent* e) {
  setInfo(d_->interactor, this, e->position(), e->modifiers());
  d_->interactor->InvokeEvent(vtkCommand::MouseMoveEvent);
}

void SceneView::wheelEvent(QWheelEvent* e) {
  d_->cameraAuto = false;
  setInfo(d_->interactor, this, e->position(), e->modifiers());
  if (e->angleDelta().y() > 0) d_->interactor->InvokeEvent(vtkCommand::MouseWheelForwardEvent);
  else if (e->angleDelta().y() < 0) d_->interactor->InvokeEvent(vtkCommand::MouseWheelBackwardEvent);
}

void SceneView::keyPressEvent(QKeyEvent* e) {
  // Only 'r' (reset camera) and 'w'/'s' (wireframe/surface) are meaningful here; other
  // VTK key bindings (e.g. 'q' quits, 'e' exits) must never reach the style.
  const QString t = e->text().toLower();
  if (t == "r") {
    resetCamera();
  } else if (t == "w" || t == "s") {
    for (auto& [id, m] : d_->meshes) m.actor->GetProperty()->SetRepresentation(t == "w" ? VTK_WIREFRAME : VTK_SURFACE);
    renderNow();
    emit allMeshesWireframeChanged(t == "w");
  } else {
    QWidget::keyPressEvent(e);
  }
}

void SceneView::enterEvent(QEnterEvent* e) {
  QWidget::enterEvent(e);
  d_->interactor->InvokeEvent(vtkCommand::EnterEvent);
}

void SceneView::leaveEvent(QEvent* e) {
  QWidget::leaveEvent(e);
  d_->interactor->InvokeEvent(vtkCommand::LeaveEvent);
}

// ---- slices ----
void SceneView::setVolume(const Volume& volume) {
  for (auto& s : d_->slices)
    if (s) d_->renderer->RemoveViewProp(s);
  d_->slices = {};
  d_->image = nullptr;
  d_->volume = volume;
  if (volume.empty()) {
    update();
    return;
  }
  d_->image = vtkSmartPointer<vtkImageData>::New();
  d_->image->SetDimensions(int(volume.nx()), int(volume.ny()), int(volume.nz()));
  d_->image->SetOrigin(0, 0, 0);
  d_->image->SetSpacing(1, 1, 1);
  auto arr = wrapVoxels(d_->volume);
  arr->SetName("voxels");
  d_->image->GetPointData()->SetScalars(arr);
  auto m = toVtk(volume.indexToWorld());
  for (int a = 0; a < 3; ++a) {
    auto s = vtkSmartPointer<vtkImageActor>::New();
    s->GetMapper()->SetInputData(d_->image);
    s->GetProperty()->SetLookupTable(d_->sliceLut);
    s->GetProperty()->UseLookupTableScalarRangeOn();
    s->GetProperty()->SetInterpolationTypeToNearest();
    s->SetUserMatrix(m);
    d_->slices[a] = s;
    const std::int64_t n = a == 0 ? volume.nx() : a == 1 ? volume.ny() : volume.nz();
    d_->sliceIndex[a] = int(n / 2);
    d_->updateSliceExtent(a);
    d_->renderer->AddViewProp(s);
  }
  update();
}

void SceneView::setSliceIndex(int axis, int index) {
  if (axis < 0 || axis > 2) return;
  if (!d_->volume.empty()) {
    const std::int64_t n = axis == 0 ? d_->volume.nx() : axis == 1 ? d_->volume.ny() : d_->volume.nz();
    index = int(std::clamp<std::int64_t>(index, 0, n - 1));
  }
  d_->sliceIndex[axis] = index;
  d_->updateSliceExtent(axis);
  update();
}

int SceneView::sliceIndex(int axis) const { return (axis >= 0 && axis < 3) ? d_->sliceIndex[axis] : 0; }

void SceneView::setSliceVisible(int axis, bool visible) {
  if (axis < 0 || axis > 2) return;
  d_->sliceVisible[axis] = visible;
  d_->updateSliceExtent(axis);
  update();
}

void SceneView::setSlicesVisible(bool visible) {
  d_->slicesVisible = visible;
  for (int a = 0; a < 3; ++a) d_->updateSliceExtent(a);
  update();
}

void SceneView::setColormap(Colormap map, double lo, double hi) {
  if (!(hi > lo)) hi = lo + 1.0;
  auto& lut = d_->sliceLut;
  lut->SetNumberOfTableValues(256);
  lut->SetRange(lo, hi);
  for (int i = 0; i < 256; ++i) {
    const double t = i / 255.0;
    double r = t, g = t, b = t;
    if (map == Colormap::Seismic) {  // blue - white - red, the usual amplitude display
      if (t < 0.5) { r = g = t * 2.0; b = 1.0; }
      else { r = 1.0; g = b = (1.0 - t) * 2.0; }
    } else if (map == Colormap::Hot) {
      r = std::min(1.0, t * 3.0);
      g = std::clamp(t * 3.0 - 1.0, 0.0, 1.0);
      b = std::clamp(t * 3.0 - 2.0, 0.0, 1.0);
    }
    lut->SetTableValue(i, r, g, b, 1.0);
  }
  lut->SetUseBelowRangeColor(false);
  lut->SetUseAboveRangeColor(false);
  lut->Build();
  lut->Modified();
  update();
}

// ---- meshes ----
int SceneView::addMesh(const TriMesh& mesh, const glm::dmat4& indexToWorld, QColor color) {
  MeshEntry e;
  auto pts = vtkSmartPointer<vtkPoints>::New();
  pts->SetDataTypeToFloat();
  pts->SetNumberOfPoints(vtkIdType(mesh.vertexCount()));
  if (!mesh.positions.empty())
    std::memcpy(pts->GetVoidPointer(0), mesh.positions.data(), mesh.positions.size() * sizeof(glm::vec3));
  auto offsets = vtkSmartPointer<vtkIdTypeArray>::New();
  auto conn = vtkSmartPointer<vtkIdTypeArray>::New();
  offsets->SetNumberOfValues(vtkIdType(mesh.triangleCount() + 1));
  conn->SetNumberOfValues(vtkIdType(mesh.triangleCount() * 3));
  for (std::size_t t = 0; t <= mesh.triangleCount(); ++t) offsets->SetValue(vtkIdType(t), vtkIdType(3 * t));
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t)
    for (int c = 0; c < 3; ++c) conn->SetValue(vtkIdType(3 * t + c), vtkIdType(mesh.triangles[t][c]));
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  cells->SetData(offsets, conn);
  e.poly = vtkSmartPointer<vtkPolyData>::New();
  e.poly->SetPoints(pts);
  e.poly->SetPolys(cells);

  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(e.poly);
  mapper->ScalarVisibilityOff();
  e.actor = vtkSmartPointer<vtkActor>::New();
  e.actor->SetMapper(mapper);
  e.actor->SetUserMatrix(toVtk(indexToWorld));
  e.actor->GetProperty()->SetColor(color.redF(), color.greenF(), color.blueF());
  e.actor->GetProperty()->SetSpecular(0.2);
  e.actor->GetProperty()->SetSpecularPower(20);

  e.highlightPoly = vtkSmartPointer<vtkPolyData>::New();
  e.highlightPoly->SetPoints(pts);  // shared: scrubbing moves the highlight too
  auto hm = vtkSmartPointer<vtkPolyDataMapper>::New();
  hm->SetInputData(e.highlightPoly);
  hm->ScalarVisibilityOff();
  // Drawn over the coincident mesh triangles.
  hm->SetResolveCoincidentTopologyToPolygonOffset();
  hm->SetRelativeCoincidentTopologyPolygonOffsetParameters(-2, -2);
  e.highlightActor = vtkSmartPointer<vtkActor>::New();
  e.highlightActor->SetMapper(hm);
  e.highlightActor->SetUserMatrix(e.actor->GetUserMatrix());
  e.highlightActor->GetProperty()->SetColor(0.15, 0.35, 1.0);
  e.highlightActor->SetVisibility(false);

  d_->renderer->AddActor(e.actor);
  d_->renderer->AddActor(e.highlightActor);
  const int id = d_->nextId++;
  d_->meshes[id] = e;
  update();
  return id;
}

void SceneView::removeMesh(int id) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  d_->renderer->RemoveActor(it->second.actor);
  d_->renderer->RemoveActor(it->second.highlightActor);
  if (it->second.lut) d_->scalarBar->SetVisibility(false);
  d_->meshes.erase(it);
  update();
}

void SceneView::setMeshPositions(int id, const std::vector<glm::vec3>& positions) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  vtkPoints* pts = it->second.poly->GetPoints();
  if (pts->GetNumberOfPoints() != vtkIdType(positions.size())) return;
  std::memcpy(pts->GetVoidPointer(0), positions.data(), positions.size() * sizeof(glm::vec3));
  pts->Modified();
  it->second.poly->Modified();
  it->second.highlightPoly->Modified();
  update();
}

void SceneView::setMeshColor(int id, QColor color) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  it->second.actor->GetProperty()->SetColor(color.redF(), color.greenF(), color.blueF());
  update();
}

void SceneView::setMeshVisible(int id, bool visible) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  it->second.actor->SetVisibility(visible);
  it->second.highlightActor->SetVisibility(visible && it->second.highlightPoly->GetNumberOfCells() > 0);
  if (it->second.lut) d_->scalarBar->SetVisibility(visible);
  update();
}

void SceneView::setMeshOpacity(int id, double opacity) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  it->second.actor->GetProperty()->SetOpacity(std::clamp(opacity, 0.0, 1.0));
  update();
}

double SceneView::meshOpacity(int id) const {
  auto it = d_->meshes.find(id);
  return it == d_->meshes.end() ? 0.0 : it->second.actor->GetProperty()->GetOpacity();
}

void SceneView::setMeshSpecular(int id, double specular) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  it->second.actor->GetProperty()->SetSpecular(std::clamp(specular, 0.0, 1.0));
  update();
}

double SceneView::meshSpecular(int id) const {
  auto it = d_->meshes.find(id);
  return it == d_->meshes.end() ? 0.0 : it->second.actor->GetProperty()->GetSpecular();
}

bool SceneView::meshWireframe(int id) const {
  auto it = d_->meshes.find(id);
  return it != d_->meshes.end() && it->second.actor->GetProperty()->GetRepresentation() == VTK_WIREFRAME;
}

void SceneView::setMeshWireframe(int id, bool wireframe) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  it->second.actor->GetProperty()->SetRepresentation(wireframe ? VTK_WIREFRAME : VTK_SURFACE);
  update();
}

void SceneView::setMeshVertexColors(int id, const std::vector<std::uint8_t>& rgb) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  auto& e = it->second;
  auto* mapper = vtkPolyDataMapper::SafeDownCast(e.actor->GetMapper());
  const vtkIdType n = e.poly->GetNumberOfPoints();
  if (rgb.size() != std::size_t(n) * 3) {
    e.poly->GetPointData()->SetScalars(nullptr);
    mapper->ScalarVisibilityOff();
    update();
    return;
  }
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetNumberOfComponents(3);
  colors->SetNumberOfTuples(n);
  std::memcpy(colors->GetVoidPointer(0), rgb.data(), rgb.size());
  e.poly->GetPointData()->SetScalars(colors);
  mapper->SetColorModeToDirectScalars();
  mapper->SetScalarModeToUsePointData();
  mapper->ScalarVisibilityOn();
  if (e.lut) {
    e.lut = nullptr;
    d_->scalarBar->SetVisibility(false);
  }
  update();
}

void SceneView::setMeshScalars(int id, const std::vector<float>& values, double lo, double hi,
                               const std::string& title) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  auto& e = it->second;
  auto* mapper = vtkPolyDataMapper::SafeDownCast(e.actor->GetMapper());
  const vtkIdType n = e.poly->GetNumberOfPoints();
  if (values.size() != std::size_t(n)) {
    e.poly->GetPointData()->SetScalars(nullptr);
    mapper->ScalarVisibilityOff();
    e.lut = nullptr;
    d_->scalarBar->SetVisibility(false);
    update();
    return;
  }
  if (!(hi > lo)) hi = lo + 1.0;
  auto arr = vtkSmartPointer<vtkFloatArray>::New();
  arr->SetName("distance");
  arr->SetNumberOfTuples(n);
  std::memcpy(arr->GetVoidPointer(0), values.data(), values.size() * sizeof(float));
  e.poly->GetPointData()->SetScalars(arr);
  e.lut = vtkSmartPointer<vtkLookupTable>::New();
  e.lut->SetHueRange(0.667, 0.0);  // blue (near) to red (far), as in thesis Fig. 4.1
  e.lut->SetRange(lo, hi);
  e.lut->Build();
  mapper->SetLookupTable(e.lut);
  mapper->SetScalarRange(lo, hi);
  mapper->SetColorModeToMapScalars();
  mapper->SetScalarModeToUsePointData();
  mapper->UseLookupTableScalarRangeOn();
  mapper->ScalarVisibilityOn();
  d_->scalarBar->SetLookupTable(e.lut);
  d_->scalarBar->SetTitle(title.c_str());
  d_->scalarBar->SetVisibility(e.actor->GetVisibility());
  update();
}

void SceneView::setMeshHighlightedTriangles(int id, const std::vector<std::uint32_t>& triangles) {
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return;
  auto& e = it->second;
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  vtkCellArray* src = e.poly->GetPolys();
  for (std::uint32_t t : triangles) {
    if (vtkIdType(t) >= src->GetNumberOfCells()) continue;
    vtkIdType npts = 0;
    const vtkIdType* ids = nullptr;
    src->GetCellAtId(vtkIdType(t), npts, ids);
    cells->InsertNextCell(npts, ids);
  }
  e.highlightPoly->SetPolys(cells);
  e.highlightPoly->Modified();
  e.highlightActor->SetVisibility(e.actor->GetVisibility() && cells->GetNumberOfCells() > 0);
  update();
}

std::vector<glm::vec3> SceneView::meshPointsForTest(int id) const {
  std::vector<glm::vec3> out;
  auto it = d_->meshes.find(id);
  if (it == d_->meshes.end()) return out;
  vtkPoints* pts = it->second.poly->GetPoints();
  out.resize(std::size_t(pts->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
    double p[3];
    pts->GetPoint(i, p);
    out[std::size_t(i)] = glm::vec3(float(p[0]), float(p[1]), float(p[2]));
  }
  return out;
}

std::size_t SceneView::highlightedTrianglesForTest(int id) const {
  auto it = d_->meshes.find(id);
  return it == d_->meshes.end() ? 0 : std::size_t(it->second.highlightPoly->GetNumberOfCells());
}

void SceneView::resetCamera() {
  auto* cam = d_->renderer->GetActiveCamera();
  // Seismic convention: look obliquely from above with k (time) growing downward on screen;
  // medical volumes: an anterior-oblique view with z up.
  cam->SetFocalPoint(0, 0, 0);
  if (d_->seismicCamera) {
    cam->SetPosition(1.0, -1.6, -1.1);
    cam->SetViewUp(0, 0, -1);
  } else {
    cam->SetPosition(1.2, -1.8, 0.9);
    cam->SetViewUp(0, 0, 1);
  }
  d_->renderer->ResetCamera();
  // ResetCamera fits the bounding sphere, which leaves a flat seismic volume small in a wide
  // view and lets a fixed zoom cut it off in a tall one: fit the projected box instead, with
  // a 6 % margin on the tighter side.
  double b[6];
  d_->renderer->ComputeVisiblePropBounds(b);
  if (vtkMath::AreBoundsInitialized(b)) {
    double extent = 0.0;  // largest |view coordinate| of a corner; the viewport is -1..1
    for (int c = 0; c < 8; ++c) {
      d_->renderer->SetWorldPoint(b[(c & 1) ? 1 : 0], b[(c & 2) ? 3 : 2], b[(c & 4) ? 5 : 4], 1.0);
      d_->renderer->WorldToView();
      double vp[3];
      d_->renderer->GetViewPoint(vp);
      extent = std::max({extent, std::abs(vp[0]), std::abs(vp[1])});
    }
    if (extent > 1e-6) cam->Zoom(0.94 / extent);
  } else {
    cam->Zoom(1.15);
  }
  d_->renderer->ResetCameraClippingRange();
  d_->cameraAuto = true;
  update();
}

void SceneView::setSeismicCamera(bool seismic) { d_->seismicCamera = seismic; }

void SceneView::setAxesVisible(bool visible) {
  d_->axesWanted = visible;
  if (d_->initialized) d_->marker->SetEnabled(visible ? 1 : 0);
  update();
}

QImage SceneView::renderToImage() {
  ensureInitialized();
  d_->window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(d_->window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOn();
  grab->Update();
  vtkImageData* img = grab->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  QImage out(dims[0], dims[1], QImage::Format_RGB888);
  auto* src = static_cast<const unsigned char*>(img->GetScalarPointer());
  for (int y = 0; y < dims[1]; ++y)  // VTK rows run bottom-up
    std::memcpy(out.scanLine(dims[1] - 1 - y), src + std::size_t(y) * dims[0] * 3, std::size_t(dims[0]) * 3);
  return out;
}

QPoint SceneView::projectWorld(const glm::dvec3& world) {
  ensureInitialized();
  d_->renderer->SetWorldPoint(world.x, world.y, world.z, 1.0);
  d_->renderer->WorldToDisplay();
  double dp[3];
  d_->renderer->GetDisplayPoint(dp);
  if (dp[2] < 0.0 || dp[2] > 1.0) return {-1, -1};
  const double dpr = devicePixelRatioF();
  return QPoint(int(dp[0] / dpr), int(height() - 1 - dp[1] / dpr));
}

}  // namespace surfwrap::gui
