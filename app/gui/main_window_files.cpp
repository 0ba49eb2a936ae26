// Main window: export (mesh, labels, Z-grid) and project files (save, open with everything
// checked before the state is replaced, clear, ask to save). Split from main_window.cpp.
#include <algorithm>

#include <QFileDialog>
#include <QFileInfo>
#include <QLabel>
#include <QMessageBox>
#include <QSignalBlocker>
#include <QStackedWidget>
#include <QStatusBar>
#include <QTreeWidget>

#include "main_window.h"
#include "mesh_tools.h"
#include "project_params.h"
#include "surfwrap/core/classification.h"
#include "surfwrap/core/error.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/basis_mesh.h"
#include "surfwrap/painter/cell_grid.h"

namespace surfwrap::gui {

namespace {
const char* kProjectFilter = "Surface Wrapping project (*.swproj)";
QString qs(const std::string& s) { return QString::fromStdString(s); }
// Project names of the colour maps, in Colormap order.
const std::array<const char*, 3> kColormapNames{"gray", "seismic", "hot"};
}  // namespace

// ---------------------------------------------------------------- export
bool MainWindow::exportMesh(const QString& path) {
  const MeshEntry* m = selectedMesh();
  if (!m) m = meshByKind(MeshKind::Wrapped);
  if (!m) m = meshByKind(MeshKind::Basis);
  if (!m) {
    reportError("There is no mesh to export.");
    return false;
  }
  try {
    // The target's vertical convention, as `surfwrap` writes it (TSurf ZPOSITIVE).
    const Volume* t = targetVolume();
    if (t) writeMesh(path.toStdString(), m->mesh, m->toWorld, meshFileOptionsFor(*t));
    else writeMesh(path.toStdString(), m->mesh, m->toWorld);
    addRecent(path);
    statusBar()->showMessage("Exported " + m->name + " to " + path, 8000);
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot export %1: %2").arg(path, e.what()));
    return false;
  }
}

bool MainWindow::exportLabels(const QString& path) {
  const MeshEntry* m = meshByKind(MeshKind::Wrapped);
  const Volume* t = targetVolume();
  if (!m || !t) {
    reportError("Run Surface Wrapping first: labels are the inside of the wrapped mesh.");
    return false;
  }
  try {
    Volume labels = voxelizeMesh(m->mesh, *t);
    writeVolume(path.toStdString(), labels, t);
    statusBar()->showMessage(QString("Exported %1 labelled voxels to %2").arg(countTargets(labels)).arg(path), 8000);
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot export %1: %2").arg(path, e.what()));
    return false;
  }
}

bool MainWindow::exportZGrid(const QString& path) {
  const MeshEntry* m = meshByKind(MeshKind::Wrapped);
  if (!m) m = selectedMesh();
  const Volume* t = targetVolume();
  if (!m || !t) {
    reportError("There is no surface to export as a Z-grid.");
    return false;
  }
  try {
    writeZGrid(path.toStdString(), meshToZGrid(m->mesh, *t), *t);
    statusBar()->showMessage("Exported Z-grid to " + path, 8000);
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot export %1: %2").arg(path, e.what()));
    return false;
  }
}

// ---------------------------------------------------------------- projects

ProjectFile MainWindow::currentProject() const {
  ProjectFile p;
  for (auto& v : volumes_) {
    p.volumePaths.push_back(v->path.toStdString());
    p.volumeOptions.push_back(v->readOptions);
  }
  p.targetVolume = std::max(0, target_);
  for (auto& m : meshes_) {
    if (m->kind == MeshKind::Imported) p.meshPaths.push_back(m->path.toStdString());
    if (m->kind == MeshKind::ZGrid) p.zgridPaths.push_back(m->path.toStdString());
  }
  try {
    Classifier c = panel_->classifier();
    p.range = c.first();
    p.range2 = c.second();
  } catch (const Error&) {
    p.range = TargetRange{0, 0};  // an inverted range in the spin boxes is not saved
  }
  p.process = panel_->mode() == ProcessMode::Wrapping ? "wrapping" : "draping";
  p.parameters = panel_->mode() == ProcessMode::Draping ? drapingParamsToWords(panel_->params(), panel_->raiseMesh())
                                                        : paramsToWords(panel_->params());
  p.cellSize = basisCellSize_;
  p.paintedCells = paintedCells_;
  if (auto* b = meshByKind(MeshKind::Basis)) p.basis = b->mesh;
  p.step = session_ ? panel_->currentStep() : -1;
  p.tightenFrom = tightenFrom_;
  for (auto& v : volumes_) p.volumeDisplay.push_back(volumeDisplayOf(*v));
  for (auto& m : meshes_) {
    const MeshDisplay d = meshDisplayOf(*m);
    switch (m->kind) {
      case MeshKind::Imported: p.meshDisplay.push_back(d); break;
      case MeshKind::ZGrid: p.zgridDisplay.push_back(d); break;
      case MeshKind::Basis: p.basisDisplay = d; break;
      case MeshKind::Wrapped: p.wrappedDisplay = d; break;
    }
  }
  return p;
}

VolumeDisplay MainWindow::volumeDisplayOf(const VolumeEntry& v) const {
  VolumeDisplay d;
  d.colormap = kColormapNames[std::size_t(v.cmap)];
  d.clip = std::array<double, 2>{v.clipLo, v.clipHi};
  d.slices = std::array<std::int64_t, 3>{v.slice[0], v.slice[1], v.slice[2]};
  d.slicesShown = v.sliceOn;
  d.visible = v.visible;
  return d;
}

MeshDisplay MainWindow::meshDisplayOf(const MeshEntry& m) const {
  MeshDisplay d;
  d.colour = std::array<std::uint8_t, 3>{std::uint8_t(m.color.red()), std::uint8_t(m.color.green()),
                                         std::uint8_t(m.color.blue())};
  d.visible = m.visible;
  d.wireframe = m.wireframe;
  d.opacity = m.opacity;
  d.specular = m.specular;
  d.highlightFixed = m.highlightFixed;
  d.showIntersections = m.showIntersections;
  const MeshEntry* ref = m.distanceTo ? meshByUid(m.distanceTo) : nullptr;
  d.distanceTo = ref ? projectItemOf(*ref) : "none";
  return d;
}

std::string MainWindow::projectItemOf(const MeshEntry& m) const {
  if (m.kind == MeshKind::Basis) return "basis";
  if (m.kind == MeshKind::Wrapped) return "wrapped";
  std::size_t index = 0;
  for (auto& other : meshes_) {
    if (other.get() == &m) break;
    index += other->kind == m.kind;
  }
  return (m.kind == MeshKind::Imported ? "mesh:" : "zgrid:") + std::to_string(index);
}

void MainWindow::restoreVolumeDisplay(VolumeEntry& v, const VolumeDisplay& d) {
  if (d.colormap)
    for (std::size_t i = 0; i < kColormapNames.size(); ++i)
      if (*d.colormap == kColormapNames[i]) v.cmap = Colormap(i);
  if (d.clip) {
    v.clipLo = (*d.clip)[0];
    v.clipHi = (*d.clip)[1];
  }
  const std::int64_t n[3] = {v.volume.nx(), v.volume.ny(), v.volume.nz()};
  if (d.slices)  // the volume file may have changed since the save: stay inside it
    for (std::size_t a = 0; a < 3; ++a) v.slice[a] = int(std::clamp<std::int64_t>((*d.slices)[a], 0, n[a] - 1));
  if (d.slicesShown) v.sliceOn = *d.slicesShown;
  if (d.visible) {
    v.visible = *d.visible;
    QSignalBlocker b(dataList_);
    v.item->setCheckState(0, v.visible ? Qt::Checked : Qt::Unchecked);
  }
  applyVolumeDisplay(v);  // the target's slices; the others show when they become the target
}

void MainWindow::restoreMeshDisplay(MeshEntry& m, const MeshDisplay& d, const std::string& item) {
  restored_.uids[item] = m.uid;
  if (d.colour) {
    m.color = QColor((*d.colour)[0], (*d.colour)[1], (*d.colour)[2]);
    view_->setMeshColor(m.viewId, m.color);
  }
  if (d.visible) {
    m.visible = *d.visible;
    view_->setMeshVisible(m.viewId, m.visible);
    QSignalBlocker b(dataList_);
    m.item->setCheckState(0, m.visible ? Qt::Checked : Qt::Unchecked);
  }
  if (d.wireframe) {
    m.wireframe = *d.wireframe;
    view_->setMeshWireframe(m.viewId, m.wireframe);
  }
  if (d.opacity) {
    m.opacity = *d.opacity;
    view_->setMeshOpacity(m.viewId, m.opacity);
  }
  if (d.specular) {
    m.specular = *d.specular;
    view_->setMeshSpecular(m.viewId, m.specular);
  }
  if (d.highlightFixed) m.highlightFixed = *d.highlightFixed;
  if (d.showIntersections) m.showIntersections = *d.showIntersections;
  if (d.distanceTo && *d.distanceTo != "none") restored_.distanceTo.emplace_back(m.uid, *d.distanceTo);
  refreshMeshColours(m);
}

void MainWindow::resolveRestoredDistances() {
  auto& pending = restored_.distanceTo;
  for (auto it = pending.begin(); it != pending.end();) {
    MeshEntry* m = meshByUid(it->first);
    const auto ref = restored_.uids.find(it->second);
    MeshEntry* to = ref == restored_.uids.end() ? nullptr : meshByUid(ref->second);
    if (m && !to) {  // not there yet (the wrapped mesh before the re-run)
      ++it;
      continue;
    }
    if (m) {
      m->distanceTo = to->uid;
      refreshMeshColours(*m);
    }
    it = pending.erase(it);
  }
  refreshDistanceTargets();
}

bool MainWindow::saveProjectTo(const QString& path) {
  try {
    saveProject(path.toStdString(), currentProject());
    projectPath_ = path;
    dirty_ = false;
    updateTitle();
    addRecent(path);
    statusBar()->showMessage("Saved " + path, 5000);
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot save %1: %2").arg(path, e.what()));
    return false;
  }
}

Volume MainWindow::readVolumeAsking(const std::string& path, VolumeReadOptions& options) {
  // The project's reading options say which series; a project without one (older files),
  // or whose series has gone from the folder, asks again. Likewise which grid of a .vdb
  // holding several float grids (older projects name none, or the named one has gone).
  if (!chooseVdbGrid(qs(path), options)) throw CancelledError();
  try {
    return readVolume(path, options);
  } catch (const Error&) {
    VolumeReadOptions again = options;
    QString notice;
    switch (reaskIfGone(qs(path), again, notice)) {
      case Reask::Chosen: {
        Volume v = readVolume(path, again);
        options = again;  // the volume's readOptions: the next save keeps the new answer
        reasked_ = true;
        return v;
      }
      case Reask::Cancelled:
        throw CancelledError();
      case Reask::NotGone:
        break;
    }
    // No series named (older projects): ask when the folder holds several.
    if (!options.dicomSeriesUid.empty() || !QFileInfo(qs(path)).isDir()) throw;
    const QString uid = chooseDicomSeries(qs(path));
    if (uid.isEmpty()) throw;
    VolumeReadOptions o = options;
    o.dicomSeriesUid = uid.toStdString();
    Volume v = readVolume(path, o);
    options = o;
    return v;
  }
}

bool MainWindow::openProject(const QString& path) {
  if (isRunning()) {
    reportError("Wait for the run to finish (or cancel it) before opening a project.");
    return false;
  }
  // Everything is read and checked before the current state is touched.
  ProjectFile p;
  DeformParams params;
  bool raise = false;
  struct ReadVolume {
    Volume volume;
    QString path;
    VolumeReadOptions options;
  };
  std::vector<ReadVolume> vols;
  reasked_ = false;
  try {
    p = loadProject(path.toStdString());
    const bool wrap = p.process == "wrapping";
    if (wrap) {
      params = paramsFromWords(p.parameters, DeformParams{});
    } else {
      const DrapingParams d = drapingParamsFromWords(p.parameters, DeformParams::drapingDefaults());
      params = d.params;
      raise = d.raise;
    }
    if (p.volumePaths.empty()) throw FormatError(path.toStdString() + ": the project names no volume");
    for (std::size_t i = 0; i < p.volumePaths.size(); ++i) {
      const QString q = qs(p.volumePaths[i]);
      VolumeReadOptions o = i < p.volumeOptions.size() ? p.volumeOptions[i] : VolumeReadOptions{};
      if (q.startsWith("demo:")) {
        vols.push_back({makeSynthetic(q.mid(5).toStdString()).volume, q, o});
      } else {
        Volume v = readVolumeAsking(p.volumePaths[i], o);
        vols.push_back({std::move(v), q, o});
      }
    }
    const Volume& t = vols[std::size_t(p.targetVolume)].volume;
    if (p.basis.empty() && !p.paintedCells.empty()) {
      // Only the paint was saved: rebuild the basis mesh from it (thesis 3.5.1).
      painter::CellGrid cells = painter::CellGrid::forVolume(t.dims(), p.cellSize);
      for (const auto& c : p.paintedCells) {
        if (!cells.contains(c[0], c[1], c[2]))
          throw FormatError(path.toStdString() + ": a painted cell lies outside the target volume");
        cells.set(c[0], c[1], c[2], true);
      }
      p.basis = painter::buildBasisMesh(cells, p.cellSize, nullptr, t.dims());
    }
    for (const auto& v : p.basis.positions)
      if (!(v.x > -2 && v.y > -2 && v.z > -2 && v.x < t.nx() + 1 && v.y < t.ny() + 1 && v.z < t.nz() + 1))
        throw FormatError(path.toStdString() + ": the basis mesh lies outside the target volume");
  } catch (const Error& e) {
    reportError(QString("Cannot open project %1: %2").arg(path, e.what()));
    return false;
  }
  clearAll();
  restored_ = {};
  for (std::size_t i = 0; i < vols.size(); ++i) {
    auto& rv = vols[i];
    addVolume(std::move(rv.volume), rv.path, rv.path.startsWith("demo:") ? "Demo: " + rv.path.mid(5) : QFileInfo(rv.path).fileName());
    volumes_.back()->readOptions = rv.options;
    if (i < p.volumeDisplay.size()) restoreVolumeDisplay(*volumes_.back(), p.volumeDisplay[i]);
  }
  target_ = -1;
  setTarget(p.targetVolume);
  if (auto* v = selectedVolume()) showVolumeOptions(*v);
  panel_->setMode(p.process == "wrapping" ? ProcessMode::Wrapping : ProcessMode::Draping, false);
  panel_->setParams(params);
  panel_->setRaiseMesh(raise);
  panel_->setTargetRanges(p.range, p.range2);
  // An import that fails (file gone) adds no entry: the display options follow the project's
  // item names, not positions in the Data List. (An import may add a basis after its entry.)
  auto lastOf = [this](MeshKind kind) {
    MeshEntry* last = nullptr;
    for (auto& m : meshes_)
      if (m->kind == kind) last = m.get();
    return last;
  };
  for (std::size_t i = 0; i < p.meshPaths.size(); ++i)
    if (importMesh(qs(p.meshPaths[i])) && i < p.meshDisplay.size())
      restoreMeshDisplay(*lastOf(MeshKind::Imported), p.meshDisplay[i], "mesh:" + std::to_string(i));
  for (std::size_t i = 0; i < p.zgridPaths.size(); ++i)
    if (importZGrid(qs(p.zgridPaths[i])) && i < p.zgridDisplay.size())
      restoreMeshDisplay(*lastOf(MeshKind::ZGrid), p.zgridDisplay[i], "zgrid:" + std::to_string(i));
  if (!p.basis.empty()) {
    setBasis(p.basis, p.cellSize, p.cellSize > 0 ? QString("Painted basis: cell size %1").arg(p.cellSize) : QString("Basis from project"));
    restoreMeshDisplay(*meshByKind(MeshKind::Basis), p.basisDisplay, "basis");
  }
  resolveRestoredDistances();
  paintedCells_ = p.paintedCells;
  projectPath_ = path;
  addRecent(path);
  dirty_ = false;
  updateTitle();
  // The project file still names the grid or series that has gone: the new answer is an
  // unsaved change, so closing asks to save it.
  if (reasked_) markDirty();
  if (p.step >= 0 && !p.basis.empty()) {
    // Cached steps are not stored: re-run, then replay Tighten Mesh and show the saved step.
    pendingStep_ = p.step;
    pendingTighten_ = p.tightenFrom;
    restored_.basis = p.basisDisplay;  // the run hides the basis: its saved tick comes back after
    restored_.wrapped = p.wrappedDisplay;
    restored_.waitingForRun = startRun();
  }
  if (!restored_.waitingForRun) restored_ = {};
  return true;
}

void MainWindow::clearAll() {
  if (isRunning()) return;
  resetSession();
  while (!meshes_.empty()) removeMeshEntry(meshes_.back()->uid);
  {
    QSignalBlocker b(dataList_);
    for (auto& v : volumes_) delete v->item;
  }
  volumes_.clear();
  target_ = -1;
  view_->setVolume(Volume{});
  volumeStatus_->clear();
  volumeStatus_->hide();
  paintedCells_.clear();
  basisCellSize_ = 0;
  panel_->setBasisAvailable(false, "No bounding mesh");
  projectPath_.clear();
  optionsStack_->setCurrentIndex(0);
}

bool MainWindow::maybeSave() {
  if (!dirty_ || !interactive_) return true;
  const auto answer = QMessageBox::question(this, "Unsaved changes",
                                            "The project has unsaved changes (paint, parameters, wrapping). Save them?",
                                            QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel);
  if (answer == QMessageBox::Cancel) return false;
  if (answer == QMessageBox::Discard) return true;
  QString p = projectPath_;
  if (p.isEmpty()) p = QFileDialog::getSaveFileName(this, "Save project", dialogFolder(), kProjectFilter);
  return !p.isEmpty() && saveProjectTo(p);
}

}  // namespace surfwrap::gui
