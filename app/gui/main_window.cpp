#include "main_window.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>

#include <QAction>
#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QColorDialog>
#include <QComboBox>
#include <QDockWidget>
#include <QDoubleSpinBox>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QDir>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QInputDialog>
#include <QLabel>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QPainter>
#include <QPointer>
#include <QPushButton>
#include <QSettings>
#include <QSignalBlocker>
#include <QSlider>
#include <QStackedWidget>
#include <QStatusBar>
#include <QThread>
#include <QTimer>
#include <QTreeWidget>
#include <QVBoxLayout>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/synth.h"
#include "surfwrap/io/mesh_io.h"
#include "surfwrap/painter/zgrid_mesh.h"
#include "surfwrap/io/volume_io.h"
#include "surfwrap/io/zgrid_io.h"
#include "surfwrap/painter/basis_mesh.h"

#include "autosave.h"
#include "mesh_tools.h"
#include "plots.h"
#include "project_params.h"
#include "read_options_dialog.h"

#if __has_include("painter/mesh_painter_window.h")
#include "painter/mesh_painter_window.h"
#include "surfwrap/painter/painter_model.h"
#define SURFWRAP_HAVE_PAINTER 1
#endif

namespace surfwrap::gui {


// Work handed to the run thread; the UI thread reads it back once the thread finished.
struct RunJob {
  TriMesh basis;
  Classifier classifier;
  DeformParams params;
  const Volume* volume = nullptr;
  std::unique_ptr<WrapSession> session;
  RunSummary summary;
  QString error;
  bool cancelled = false;
  double seconds = 0.0;

  // Progress that forwards (throttled) to the panel through queued calls.
  struct Reporter : CancellableProgress {
    QPointer<ProcessPanel> panel;
    std::chrono::steady_clock::time_point last{};
    void report(double fraction, std::string_view stage) override {
      const auto now = std::chrono::steady_clock::now();
      if (now - last < std::chrono::milliseconds(40) && fraction < 1.0) return;
      last = now;
      QString s = QString::fromUtf8(stage.data(), qsizetype(stage.size()));
      QPointer<ProcessPanel> p = panel;
      QMetaObject::invokeMethod(
          p.data(), [p, fraction, s] { if (p) p->setProgress(fraction, s); }, Qt::QueuedConnection);
    }
  } progress;
};

namespace {
constexpr int kKindRole = Qt::UserRole + 1;  // 1 = volume, 2 = mesh
constexpr int kIdRole = Qt::UserRole + 2;    // volume index or mesh uid
const char* kProjectFilter = "Surface Wrapping project (*.swproj)";
const char* kVolumeFilter =
    "Volumes (*.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd *.sgy *.segy *.vdb);;All files (*)";
const char* kMeshFilter = "Meshes (*.ply *.obj *.stl *.vtp *.ts)";

QString qs(const std::string& s) { return QString::fromStdString(s); }

bool isMeshPath(const QString& p) {
  const QString l = p.toLower();
  return l.endsWith(".ply") || l.endsWith(".obj") || l.endsWith(".stl") || l.endsWith(".vtp") || l.endsWith(".ts");
}

// False only when no voxel can be in `r`: it misses the histogram's value span, or every bin it
// touches is empty (a bin it only partly covers counts as possibly selected).
bool rangeMaySelect(const Histogram& h, const TargetRange& r) {
  if (h.counts.empty() || r.hi < h.lo || r.lo > h.hi) return false;
  const double w = h.binWidth();
  if (!(w > 0)) return true;  // a constant volume inside the range
  const auto n = std::int64_t(h.counts.size());
  const std::int64_t b0 = std::clamp(std::int64_t(std::floor((r.lo - h.lo) / w)), std::int64_t(0), n - 1);
  const std::int64_t b1 = std::clamp(std::int64_t(std::floor((r.hi - h.lo) / w)), std::int64_t(0), n - 1);
  for (std::int64_t b = b0; b <= b1; ++b)
    if (h.counts[std::size_t(b)] > 0) return true;
  return false;
}

QColor nextMeshColor(int n) {
  static const QColor colors[] = {QColor(240, 200, 80), QColor(120, 200, 120), QColor(200, 140, 230),
                                  QColor(90, 200, 220), QColor(230, 150, 90)};
  return colors[n % 5];
}
}  // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle("Surface Wrapping");
  setAcceptDrops(true);
  view_ = new SceneView(this);
  view_->setObjectName("sceneView");
  setCentralWidget(view_);
  connect(view_, &SceneView::frameRendered, this, [this](double ms) {
    lastScrubMs_ = ms;
    const auto* w = meshByKind(MeshKind::Wrapped);
    qInfo("scrub: step %d shown in %.1f ms (slider change to rendered frame, %zu vertices)", panel_->currentStep(), ms,
          w ? w->mesh.vertexCount() : std::size_t(0));
  });
  buildDocks();
  buildMenus();
  // Permanent fields on the right of the status bar, as in Slicer/Petrel: what the target
  // is, and when the work was last autosaved (the crash-safety the user relies on).
  volumeStatus_ = new QLabel;
  volumeStatus_->setObjectName("volumeStatus");
  volumeStatus_->setToolTip("The target volume: name, voxels along i x j x k, voxel type");
  autosaveStatus_ = new QLabel;
  autosaveStatus_->setObjectName("autosaveStatus");
  for (QLabel* l : {volumeStatus_, autosaveStatus_}) {
    l->setFrameStyle(QFrame::StyledPanel | QFrame::Sunken);
    l->setContentsMargins(6, 0, 6, 0);
    statusBar()->addPermanentWidget(l);
    l->hide();  // an empty framed field is clutter: shown once it has something to say
  }
  statusBar()->showMessage("Open a volume (Ctrl+O), or use the demo: Basis from Volume Box, then Run (Ctrl+R).");
  restoreSettings();
  setupAutosave();  // autosave.cpp
}

MainWindow::~MainWindow() {
  if (runThread_) {
    job_->progress.cancel();
    runThread_->wait();
  }
  session_.reset();
}

// ---------------------------------------------------------------- layout
void MainWindow::buildDocks() {
  // Data List (C.1 pane 1) and the display options of the selected item.
  auto* left = new QWidget;
  auto* leftLayout = new QVBoxLayout(left);
  leftLayout->setContentsMargins(4, 4, 4, 4);
  dataList_ = new QTreeWidget;
  dataList_->setObjectName("dataList");
  dataList_->setHeaderHidden(true);
  dataList_->setToolTip("Data List: tick an item to show it in the 3D Display; select it to edit its display options.");
  auto root = [&](const char* name) {
    auto* it = new QTreeWidgetItem(dataList_, QStringList(name));
    it->setFlags(Qt::ItemIsEnabled);
    it->setExpanded(true);
    QFont f = it->font(0);
    f.setBold(true);
    it->setFont(0, f);
    return it;
  };
  volumesRoot_ = root("Volumes");
  paintRoot_ = root("Painted Regions");
  meshesRoot_ = root("Meshes");
  zgridsRoot_ = root("Z-grids");
  leftLayout->addWidget(dataList_, 2);

  optionsStack_ = new QStackedWidget;
  auto* none = new QLabel("Select an item in the Data List to see its display options.");
  none->setWordWrap(true);
  optionsStack_->addWidget(none);

  auto* volPage = new QWidget;
  auto* vf = new QFormLayout(volPage);
  cmapCombo_ = new QComboBox;
  cmapCombo_->setObjectName("colormap");
  cmapCombo_->addItems({"Gray", "Seismic", "Hot"});
  cmapCombo_->setToolTip("Colour map of the slices.");
  vf->addRow("Colour map", cmapCombo_);
  clipLo_ = new QDoubleSpinBox;
  clipHi_ = new QDoubleSpinBox;
  for (auto* s : {clipLo_, clipHi_}) {
    s->setRange(-1e12, 1e12);
    s->setDecimals(3);
    s->setKeyboardTracking(false);
  }
  clipLo_->setObjectName("clipLow");
  clipHi_->setObjectName("clipHigh");
  clipLo_->setToolTip("Histogram clip range, low end: values below show in the first colour.");
  clipHi_->setToolTip("Histogram clip range, high end: values above show in the last colour.");
  vf->addRow("Clip low", clipLo_);
  vf->addRow("Clip high", clipHi_);
  for (int a = 0; a < 3; ++a) {
    sliceChecks_[a] = new QCheckBox;
    sliceChecks_[a]->setChecked(true);
    sliceChecks_[a]->setObjectName(QString("sliceShown%1").arg(a));
    sliceChecks_[a]->setToolTip("Show this slice");
    sliceSliders_[a] = new QSlider(Qt::Horizontal);
    sliceSliders_[a]->setObjectName(QString("slice%1").arg(a));
    sliceSliders_[a]->setToolTip("Slice position");
    sliceLabels_[a] = new QLabel;
    sliceLabels_[a]->setMinimumWidth(110);
    auto* row = new QHBoxLayout;
    row->addWidget(sliceChecks_[a]);
    row->addWidget(sliceSliders_[a], 1);
    row->addWidget(sliceLabels_[a]);
    vf->addRow(row);
    connect(sliceSliders_[a], &QSlider::valueChanged, this, [this, a](int v) {
      if (auto* vol = selectedVolume()) {
        vol->slice[std::size_t(a)] = v;
        applyVolumeDisplay(*vol);
        markDirty();  // display options are saved in projects
      }
    });
    connect(sliceChecks_[a], &QCheckBox::toggled, this, [this, a](bool on) {
      if (auto* vol = selectedVolume()) {
        vol->sliceOn[std::size_t(a)] = on;
        applyVolumeDisplay(*vol);
        markDirty();
      }
    });
  }
  connect(cmapCombo_, &QComboBox::currentIndexChanged, this, [this](int i) {
    if (auto* vol = selectedVolume()) {
      vol->cmap = Colormap(i);
      applyVolumeDisplay(*vol);
      markDirty();
    }
  });
  for (auto* s : {clipLo_, clipHi_})
    connect(s, &QDoubleSpinBox::valueChanged, this, [this] {
      if (auto* vol = selectedVolume()) {
        vol->clipLo = clipLo_->value();
        vol->clipHi = clipHi_->value();
        applyVolumeDisplay(*vol);
        markDirty();
      }
    });
  optionsStack_->addWidget(volPage);

  auto* meshPage = new QWidget;
  auto* mf = new QFormLayout(meshPage);
  meshInfo_ = new QLabel;
  meshInfo_->setWordWrap(true);
  mf->addRow(meshInfo_);
  colorButton_ = new QPushButton("Colour...");
  colorButton_->setObjectName("meshColour");
  colorButton_->setToolTip("Mesh colour");
  mf->addRow("Colour", colorButton_);
  wireframeCheck_ = new QCheckBox("Wireframe");
  wireframeCheck_->setObjectName("meshWireframe");
  wireframeCheck_->setToolTip("Draw the mesh edges instead of a surface.");
  mf->addRow(wireframeCheck_);
  opacitySpin_ = new QDoubleSpinBox;
  opacitySpin_->setObjectName("meshOpacity");
  opacitySpin_->setRange(0.0, 1.0);
  opacitySpin_->setSingleStep(0.1);
  opacitySpin_->setDecimals(2);
  opacitySpin_->setToolTip("Opacity: 1 = opaque; lower it to see the slices and other meshes through this one.");
  mf->addRow("Opacity", opacitySpin_);
  specularSpin_ = new QDoubleSpinBox;
  specularSpin_->setObjectName("meshSpecular");
  specularSpin_->setRange(0.0, 1.0);
  specularSpin_->setSingleStep(0.1);
  specularSpin_->setDecimals(2);
  specularSpin_->setToolTip("Specular highlighting: 0 = matte, 1 = glossy; highlights show the surface's relief.");
  mf->addRow("Specular", specularSpin_);
  fixedCheck_ = new QCheckBox("Highlight Fixed Vertices");
  fixedCheck_->setObjectName("highlightFixed");
  fixedCheck_->setToolTip("Vertices fixed on target voxels in light red; those sharp enough for Surface "
                          "Permeability in dark red (C.6.2).");
  mf->addRow(fixedCheck_);
  intersectCheck_ = new QCheckBox("Show Intersections");
  intersectCheck_->setObjectName("showIntersections");
  intersectCheck_->setToolTip("Highlight in blue where the mesh intersects itself (C.6.1).");
  mf->addRow(intersectCheck_);
  distanceCombo_ = new QComboBox;
  distanceCombo_->setObjectName("distanceTo");
  distanceCombo_->setToolTip("Colour the mesh by its distance to another mesh or Z-grid, with a colour bar.");
  mf->addRow("Distance to", distanceCombo_);
  connect(colorButton_, &QPushButton::clicked, this, [this] {
    auto* m = selectedMesh();
    if (!m) return;
    QColor c = QColorDialog::getColor(m->color, this, "Mesh colour");
    if (!c.isValid()) return;
    m->color = c;
    view_->setMeshColor(m->viewId, c);
    refreshMeshColours(*m);
    markDirty();
  });
  // W / S in the 3D view switch every mesh: keep the flags (saved in projects) and the
  // checkbox of the selected mesh in step with what is drawn.
  connect(view_, &SceneView::allMeshesWireframeChanged, this, [this](bool on) {
    for (auto& m : meshes_) m->wireframe = on;
    if (selectedMesh()) {
      QSignalBlocker b(wireframeCheck_);
      wireframeCheck_->setChecked(on);
    }
    if (!meshes_.empty()) markDirty();
  });
  connect(wireframeCheck_, &QCheckBox::toggled, this, [this](bool on) {
    if (auto* m = selectedMesh()) {
      m->wireframe = on;
      view_->setMeshWireframe(m->viewId, on);
      markDirty();
    }
  });
  connect(opacitySpin_, &QDoubleSpinBox::valueChanged, this, [this](double v) {
    if (auto* m = selectedMesh()) {
      m->opacity = v;
      view_->setMeshOpacity(m->viewId, v);
      markDirty();
    }
  });
  connect(specularSpin_, &QDoubleSpinBox::valueChanged, this, [this](double v) {
    if (auto* m = selectedMesh()) {
      m->specular = v;
      view_->setMeshSpecular(m->viewId, v);
      markDirty();
    }
  });
  connect(fixedCheck_, &QCheckBox::toggled, this, [this](bool on) {
    if (auto* m = selectedMesh()) {
      m->highlightFixed = on;
      refreshMeshColours(*m);
      markDirty();
    }
  });
  connect(intersectCheck_, &QCheckBox::toggled, this, [this](bool on) {
    if (auto* m = selectedMesh()) {
      m->showIntersections = on;
      refreshMeshColours(*m);
      markDirty();
    }
  });
  connect(distanceCombo_, &QComboBox::activated, this, [this](int i) {
    if (auto* m = selectedMesh()) {
      m->distanceTo = distanceCombo_->itemData(i).toInt();
      refreshMeshColours(*m);
      markDirty();
    }
  });
  optionsStack_->addWidget(meshPage);
  leftLayout->addWidget(optionsStack_, 3);

  auto* leftDock = new QDockWidget("Data List", this);
  leftDock->setObjectName("dataDock");
  leftDock->setWidget(left);
  leftDock->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::LeftDockWidgetArea, leftDock);

  // Properties Inspector of the process (C.1 pane 3).
  panel_ = new ProcessPanel;
  panel_->setObjectName("processPanel");
  auto* rightDock = new QDockWidget("Surface Wrapping", this);
  rightDock->setObjectName("processDock");
  rightDock->setWidget(panel_);  // the panel scrolls its parameters itself, Run stays in view
  rightDock->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::RightDockWidgetArea, rightDock);

  connect(panel_, &ProcessPanel::modeChanged, this, [this, rightDock](ProcessMode m) {
    rightDock->setWindowTitle(m == ProcessMode::Wrapping ? "Surface Wrapping" : "Surface Draping");
    resetSession();
    if (auto* b = meshByKind(MeshKind::Basis)) removeMeshEntry(b->uid);
    paintedCells_.clear();  // paint belongs to the wrapping basis just removed
    basisCellSize_ = 0;
    panel_->setBasisAvailable(false, m == ProcessMode::Wrapping ? "No bounding mesh" : "No initial surface");
    markDirty();
  });
  connect(panel_, &ProcessPanel::basisFromBoxRequested, this, [this] { basisFromBox(); });
  connect(panel_, &ProcessPanel::runRequested, this, [this] { startRun(); });
  connect(panel_, &ProcessPanel::cancelRequested, this, [this] { cancelRun(); });
  connect(panel_, &ProcessPanel::tightenRequested, this, [this] { tighten(); });
  connect(panel_, &ProcessPanel::stepChanged, this, &MainWindow::onStepChanged);
  connect(panel_, &ProcessPanel::parametersChanged, this, [this] { markDirty(); });
  connect(panel_, &ProcessPanel::rangesChanged, this, [this] { markDirty(); });
  connect(panel_, &ProcessPanel::paintRequested, this, [this] { openPainter(); });

  // Right click on an item: what a Slicer/Petrel user looks for there.
  dataList_->setContextMenuPolicy(Qt::CustomContextMenu);
  connect(dataList_, &QTreeWidget::customContextMenuRequested, this, [this](const QPoint& pos) {
    QTreeWidgetItem* it = dataList_->itemAt(pos);
    if (!it) return;
    dataList_->setCurrentItem(it);
    const MeshEntry* m = selectedMesh();
    if (!m) return;
    QMenu menu(this);
    menu.addAction("Export Mesh...", this, [this] {
      const QString p = QFileDialog::getSaveFileName(this, "Export mesh (world coordinates)", dialogFolder(), kMeshFilter);
      if (!p.isEmpty()) exportMesh(p);
    });
    QAction* rm = menu.addAction("Remove from Data List", this, [this] { removeSelectedItem(); });
    rm->setShortcut(QKeySequence::Delete);
    rm->setEnabled(m->kind == MeshKind::Imported || m->kind == MeshKind::ZGrid);
    menu.exec(dataList_->viewport()->mapToGlobal(pos));
  });
  connect(dataList_, &QTreeWidget::itemSelectionChanged, this, &MainWindow::onSelectionChanged);
  connect(dataList_, &QTreeWidget::itemChanged, this, &MainWindow::onItemChanged);
}

MeshPainterWindow* MainWindow::openPainter() {
  const Volume* t = targetVolume();
  if (!t) {
    reportError("Open a target volume first.");
    return nullptr;
  }
#ifdef SURFWRAP_HAVE_PAINTER
  try {
    auto* w = new MeshPainterWindow(*t, panel_->classifier(), this);
    w->setObjectName("meshPainter");
    w->setAttribute(Qt::WA_DeleteOnClose);
    // Display Volume menu (C.3.3.2): the other loaded volumes on the target's grid (others
    // are not offered: the painter refuses them since paint cells follow the target grid).
    for (std::size_t i = 0; i < volumes_.size(); ++i)
      if (int(i) != target_ && volumes_[i]->volume.dims() == t->dims()) w->addDisplayVolume(volumes_[i]->name, volumes_[i]->volume);
    // Continue from the current paint (e.g. a reopened project or an earlier session).
    if (!paintedCells_.empty() && basisCellSize_ > 0) {
      w->model().setCellSize(basisCellSize_);
      painter::CellGrid cells = painter::CellGrid::forVolume(t->dims(), basisCellSize_);
      for (const auto& c : paintedCells_)
        if (cells.contains(c[0], c[1], c[2])) cells.set(c[0], c[1], c[2], true);
      w->model().setCells(cells);
    }
    connect(w, &MeshPainterWindow::basisMeshReady, this, [this, w](const TriMesh& mesh, int cellSize) {
      setBasis(mesh, cellSize, QString("Painted basis: cell size %1").arg(cellSize));
      // Keep the paint itself for the project file (volumes by path + painted cells).
      paintedCells_ = paintedCellList(w->model().cells());
    });
    w->show();
    return w;
  } catch (const Error& e) {
    reportError(e.what());
    return nullptr;
  }
#else
  reportError("The Mesh Painter is not part of this build; use Basis from Volume Box.");
  return nullptr;
#endif
}

void MainWindow::buildMenus() {
  auto* file = menuBar()->addMenu("&File");
  auto add = [this](QMenu* menu, const QString& text, QKeySequence key, auto slot, const QString& tip = {}) {
    auto* a = menu->addAction(text);
    if (!key.isEmpty()) a->setShortcut(key);
    if (!tip.isEmpty()) a->setStatusTip(tip);
    connect(a, &QAction::triggered, this, slot);
    return a;
  };
  add(file, "&Open Volume...", QKeySequence::Open, [this] {
    const QString p = QFileDialog::getOpenFileName(this, "Open volume", dialogFolder(), kVolumeFilter);
    if (!p.isEmpty()) openVolume(p);
  });
  add(file, "Open DICOM &Folder...", QKeySequence(), [this] {
    const QString p = QFileDialog::getExistingDirectory(this, "Open DICOM series folder", dialogFolder());
    if (!p.isEmpty()) openVolume(p);
  });
  add(file, "Open SEG-Y with &Options...", QKeySequence(), [this] {
    const QString p = QFileDialog::getOpenFileName(this, "Open SEG-Y", dialogFolder(), "SEG-Y (*.sgy *.segy *.SGY *.SEGY)");
    if (!p.isEmpty()) openSegyWithOptions(p);
  }, "Open a SEG-Y file whose inline/crossline numbers are not at bytes 189/193, or whose vertical axis is depth");
  recentMenu_ = file->addMenu("Open &Recent");
  rebuildRecentMenu();
  auto* demos = file->addMenu("&Demo Data");
  add(demos, "Seismic &Salt Dome", QKeySequence(), [this] { loadDemo("salt-dome"); });
  add(demos, "&MR Phantom", QKeySequence(), [this] { loadDemo("mr-phantom"); });
  add(demos, "Faulted &Horizon (draping)", QKeySequence(), [this] { loadDemo("faulted-horizon"); });
  file->addSeparator();
  add(file, "Import &Mesh...", QKeySequence("Ctrl+M"), [this] {
    const QString p = QFileDialog::getOpenFileName(this, "Import mesh", dialogFolder(), kMeshFilter);
    if (!p.isEmpty()) importMesh(p);
  });
  add(file, "Import &Z-grid...", QKeySequence(), [this] {
    const QString p = QFileDialog::getOpenFileName(this, "Import Z-grid", dialogFolder(), "Z-grids (*.xyz *.zmap *.txt *.dat)");
    if (!p.isEmpty()) importZGrid(p);
  });
  file->addSeparator();
  add(file, "Open &Project...", QKeySequence("Ctrl+Shift+O"), [this] {
    if (!maybeSave()) return;
    const QString p = QFileDialog::getOpenFileName(this, "Open project", dialogFolder(), kProjectFilter);
    if (!p.isEmpty()) openProject(p);
  });
  add(file, "&Save Project", QKeySequence::Save, [this] {
    QString p = projectPath_;
    if (p.isEmpty()) p = QFileDialog::getSaveFileName(this, "Save project", dialogFolder(), kProjectFilter);
    if (!p.isEmpty()) saveProjectTo(p);
  });
  add(file, "Save Project &As...", QKeySequence::SaveAs, [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Save project", dialogFolder(), kProjectFilter);
    if (!p.isEmpty()) saveProjectTo(p);
  });
  file->addSeparator();
  add(file, "&Export Mesh...", QKeySequence("Ctrl+E"), [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Export mesh (world coordinates)", dialogFolder(), kMeshFilter);
    if (!p.isEmpty()) exportMesh(p);
  });
  add(file, "Export &Labels...", QKeySequence("Ctrl+L"), [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Export label map", dialogFolder(), "Label maps (*.nii.gz *.nii *.nrrd *.mha)");
    if (!p.isEmpty()) exportLabels(p);
  });
  add(file, "Export Z-&grid...", QKeySequence(), [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Export Z-grid", dialogFolder(), "Z-grids (*.xyz *.zmap)");
    if (!p.isEmpty()) exportZGrid(p);
  });
  add(file, "Save Screens&hot...", QKeySequence("Ctrl+Shift+P"), [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Save screenshot", dialogFolder(), "PNG (*.png)");
    if (!p.isEmpty() && !composeScreenshot().save(p)) reportError("cannot write " + p);
  });
  file->addSeparator();
  add(file, "&Quit", QKeySequence::Quit, [this] { close(); });

  auto* edit = menuBar()->addMenu("&Edit");
  add(edit, "&Remove from Data List", QKeySequence::Delete, [this] { removeSelectedItem(); },
      "Removes the selected imported mesh or Z-grid (the files stay on disk)");

  auto* proc = menuBar()->addMenu("&Process");
  add(proc, "&Paint Initial Bounding Mesh...", QKeySequence("Ctrl+P"), [this] { emit panel_->paintRequested(); });
  add(proc, "&Basis from Volume Box", QKeySequence("Ctrl+B"), [this] { basisFromBox(); });
  add(proc, "&Run", QKeySequence("Ctrl+R"), [this] { startRun(); });
  add(proc, "&Cancel Run", QKeySequence(Qt::Key_Escape), [this] { cancelRun(); });
  add(proc, "&Tighten Mesh", QKeySequence("Ctrl+T"), [this] { tighten(); });
  add(proc, "&Next Step", QKeySequence("Ctrl+Right"), [this] { panel_->setCurrentStep(panel_->currentStep() + 1); });
  add(proc, "Pre&vious Step", QKeySequence("Ctrl+Left"), [this] { panel_->setCurrentStep(panel_->currentStep() - 1); });
  add(proc, "&Last Step", QKeySequence("Ctrl+End"), [this] { panel_->setCurrentStep(panel_->stepCount() - 1); });
  add(proc, "&First Step", QKeySequence("Ctrl+Home"), [this] { panel_->setCurrentStep(0); });
  proc->addSeparator();
  add(proc, "Surface &Wrapping", QKeySequence("Ctrl+1"), [this] { panel_->setMode(ProcessMode::Wrapping); });
  add(proc, "Surface &Draping", QKeySequence("Ctrl+2"), [this] { panel_->setMode(ProcessMode::Draping); });

  auto* viewMenu = menuBar()->addMenu("&View");
  add(viewMenu, "&Reset Camera", QKeySequence("Ctrl+0"), [this] { view_->resetCamera(); });
  auto* axes = viewMenu->addAction("Show &Axes");
  axes->setCheckable(true);
  axes->setChecked(true);
  connect(axes, &QAction::toggled, view_, &SceneView::setAxesVisible);
  auto* slices = viewMenu->addAction("Show &Slices");
  slices->setCheckable(true);
  slices->setChecked(true);
  slices->setShortcut(QKeySequence("Ctrl+Shift+L"));
  connect(slices, &QAction::toggled, view_, &SceneView::setSlicesVisible);

  auto* help = menuBar()->addMenu("&Help");
  add(help, "&Keyboard Shortcuts", QKeySequence::HelpContents, [this] {
    QMessageBox box(QMessageBox::Information, "Keyboard shortcuts", shortcutHelpText(), QMessageBox::Ok, this);
    box.setTextFormat(Qt::RichText);
    box.exec();
  });
  add(help, "&About", QKeySequence(), [this] {
    QMessageBox::about(this, "About Surface Wrapping",
                       "Surface Wrapping: semi-automatic 3D segmentation by deformable meshes, after "
                       "J. A. Carlson's thesis.");
  });
}

QString MainWindow::shortcutHelpText() const {
  // Built from the menus themselves, so the list is complete and never disagrees with them.
  QString rows;
  std::function<void(const QMenu*, const QString&)> walk = [&](const QMenu* menu, const QString& path) {
    for (QAction* a : menu->actions()) {
      const QString name = QString(a->text()).remove('&');
      if (a->menu()) {
        walk(a->menu(), path + name + " > ");
      } else if (!a->shortcut().isEmpty()) {
        rows += QString("<tr><td>%1</td><td>&nbsp;&nbsp;<b>%2</b></td></tr>")
                    .arg((path + name).toHtmlEscaped(), a->shortcut().toString(QKeySequence::NativeText).toHtmlEscaped());
      }
    }
  };
  for (QAction* top : menuBar()->actions())
    if (top->menu()) walk(top->menu(), QString(top->text()).remove('&') + " > ");
  rows += "<tr><td>3D Display: reset camera / wireframe / surface</td><td>&nbsp;&nbsp;<b>R</b> / <b>W</b> / <b>S</b></td></tr>";
  rows += "<tr><td>3D Display: rotate / pan / zoom</td><td>&nbsp;&nbsp;left drag / middle or Shift+left drag / "
          "right drag or wheel</td></tr>";
  return "<table>" + rows + "</table>";
}

// ---------------------------------------------------------------- settings
void MainWindow::restoreSettings() {
  QSettings s;
  if (s.contains("window/geometry")) restoreGeometry(s.value("window/geometry").toByteArray());
  else resize(1500, 900);
  if (s.contains("window/state")) restoreState(s.value("window/state").toByteArray());
  const QString mode = s.value("process/mode", "wrapping").toString();
  panel_->setMode(mode == "draping" ? ProcessMode::Draping : ProcessMode::Wrapping, true);
  s.beginGroup("params");
  ParamWords words;
  for (const QString& k : s.childKeys()) words.emplace_back(k.toStdString(), s.value(k).toString().toStdString());
  s.endGroup();
  if (!words.empty()) {
    try {
      if (panel_->mode() == ProcessMode::Draping) {
        const DrapingParams d = drapingParamsFromWords(words, panel_->params());
        panel_->setParams(d.params);
        panel_->setRaiseMesh(d.raise);
      } else {
        panel_->setParams(paramsFromWords(words, panel_->params()));
      }
    } catch (const Error&) {
      // Stale or hand-edited settings: keep the thesis defaults.
    }
  }
  dirty_ = false;
  updateTitle();
}

void MainWindow::saveSettings() {
  QSettings s;
  s.setValue("window/geometry", saveGeometry());
  s.setValue("window/state", saveState());
  s.setValue("process/mode", panel_->mode() == ProcessMode::Draping ? "draping" : "wrapping");
  s.remove("params");
  s.beginGroup("params");
  const ParamWords words = panel_->mode() == ProcessMode::Draping
                               ? drapingParamsToWords(panel_->params(), panel_->raiseMesh())
                               : paramsToWords(panel_->params());
  for (const auto& [k, v] : words) s.setValue(qs(k), qs(v));
  s.endGroup();
}

QString MainWindow::dialogFolder() const { return QSettings().value("files/lastFolder").toString(); }

namespace {
// "files/recentOptions" entries: the readOptionWords of one volume joined by spaces, a tab,
// then its path (the words hold no whitespace, so the first tab ends them).
constexpr const char* kRecentOptionsKey = "files/recentOptions";
QString recentOptionsPath(const QString& entry) {
  const auto tab = entry.indexOf('\t');
  return tab < 0 ? QString() : entry.mid(tab + 1);
}
}  // namespace

void MainWindow::addRecent(const QString& path, const VolumeReadOptions& options) {
  QSettings s;
  QStringList list = s.value("files/recent").toStringList();
  list.removeAll(path);
  list.prepend(path);
  while (list.size() > 8) list.removeLast();
  s.setValue("files/recent", list);
  s.setValue("files/lastFolder", QFileInfo(path).absolutePath());
  // This path's options replace what was remembered for it; entries whose path left the
  // list go with it.
  QStringList opts;
  try {
    QStringList words;
    for (const auto& [k, v] : readOptionWords(options)) words << qs(k) << qs(v);
    if (!words.isEmpty()) opts << words.join(' ') + '\t' + path;
  } catch (const Error&) {
    // Options no reader accepts were never used to open anything: remember none.
  }
  for (const QString& e : s.value(kRecentOptionsKey).toStringList()) {
    const QString p = recentOptionsPath(e);
    if (p != path && list.contains(p)) opts << e;
  }
  if (opts.isEmpty()) s.remove(kRecentOptionsKey);
  else s.setValue(kRecentOptionsKey, opts);
  rebuildRecentMenu();
}

VolumeReadOptions MainWindow::recentReadOptions(const QString& path) {
  VolumeReadOptions o;
  for (const QString& e : QSettings().value(kRecentOptionsKey).toStringList()) {
    if (recentOptionsPath(e) != path) continue;
    const QStringList words = e.left(e.indexOf('\t')).split(' ', Qt::SkipEmptyParts);
    try {
      if (words.size() % 2 != 0) throw ValueError("odd number of words");
      for (qsizetype i = 0; i + 1 < words.size(); i += 2)
        applyReadOptionWord(o, words[i].toStdString(), words[i + 1].toStdString());
    } catch (const Error& err) {
      // Hand-edited or from a newer version: the defaults (a SEG-Y that needs other bytes
      // is then refused with a pointer to Open SEG-Y with Options).
      statusBar()->showMessage(QString("Ignoring the remembered reading options of %1: %2").arg(path, err.what()), 10000);
      return VolumeReadOptions{};
    }
    break;
  }
  return o;
}

void MainWindow::rebuildRecentMenu() {
  if (!recentMenu_) return;
  recentMenu_->clear();
  const QStringList list = QSettings().value("files/recent").toStringList();
  for (const QString& p : list) {
    auto* a = recentMenu_->addAction(QFileInfo(p).fileName());
    a->setToolTip(p);
    connect(a, &QAction::triggered, this, [this, p] { openRecent(p); });
  }
  recentMenu_->setEnabled(!list.isEmpty());
}

void MainWindow::openRecent(const QString& path) { openAny(path, recentReadOptions(path)); }

void MainWindow::openAny(const QString& path, const VolumeReadOptions& options) {
  if (path.endsWith(".swproj", Qt::CaseInsensitive)) {
    if (maybeSave()) openProject(path);
  } else if (isMeshPath(path)) {
    importMesh(path);
  } else if (path.endsWith(".xyz", Qt::CaseInsensitive) || path.endsWith(".zmap", Qt::CaseInsensitive)) {
    importZGrid(path);
  } else {
    openVolume(path, options);
  }
}

void MainWindow::reportError(const QString& what) {
  lastError_ = what;
  statusBar()->showMessage(what, 10000);
  if (interactive_) QMessageBox::warning(this, "Surface Wrapping", what);
  else std::fprintf(stderr, "surfwrap-gui: %s\n", what.toLocal8Bit().constData());
}

void MainWindow::updateTitle() {
  QString name = projectPath_.isEmpty() ? QString("untitled") : QFileInfo(projectPath_).fileName();
  setWindowTitle(QString("%1%2 - Surface Wrapping").arg(name, dirty_ ? "*" : ""));
}

// ---------------------------------------------------------------- volumes
bool MainWindow::loadDemo(const QString& name, int size, int paintCell) {
  if (isRunning()) {
    reportError("Wait for the run to finish (or cancel it) before loading other data.");
    return false;
  }
  try {
    SynthOptions opt;
    opt.size = size;
    SynthVolume s = makeSynthetic(name.toStdString(), opt);
    clearAll();
    addVolume(s.volume, "demo:" + name, "Demo: " + name);
    panel_->setTargetRanges(s.range, s.range2);
    if (name == "faulted-horizon") {
      panel_->setMode(ProcessMode::Draping);
    } else if (!s.truth.empty()) {
      // Stand-in for a user's rough paint so Run works at once: the cells of the true
      // object grown by one cell, at cell size 4 (what a quick paint session gives).
      const int kCell = std::max(1, paintCell);
      painter::CellGrid truthCells = painter::cellsFromMask(s.truth, kCell);
      painter::CellGrid grown(truthCells.dims());
      const auto& d = truthCells.dims();
      for (std::int64_t c = 0; c < d.nz; ++c)
        for (std::int64_t b = 0; b < d.ny; ++b)
          for (std::int64_t a = 0; a < d.nx; ++a) {
            if (!truthCells.get(a, b, c)) continue;
            for (int dz = -1; dz <= 1; ++dz)
              for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                  if (grown.contains(a + dx, b + dy, c + dz)) grown.set(a + dx, b + dy, c + dz, true);
          }
      paintedCells_.clear();
      for (std::int64_t c = 0; c < d.nz; ++c)
        for (std::int64_t b = 0; b < d.ny; ++b)
          for (std::int64_t a = 0; a < d.nx; ++a)
            if (grown.get(a, b, c)) paintedCells_.push_back({std::int32_t(a), std::int32_t(b), std::int32_t(c)});
      auto cells = paintedCells_;
      setBasis(painter::buildBasisMesh(grown, kCell, nullptr, s.volume.dims()), kCell,
               QString("Demo paint: the object grown by one cell (cell size %1)").arg(kCell));
      paintedCells_ = cells;
    }
    statusBar()->showMessage(qs(s.description), 8000);
    dirty_ = false;
    updateTitle();
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot create demo %1: %2").arg(name, e.what()));
    return false;
  }
}

QString MainWindow::chooseDicomSeries(const QString& path, const QString& gone) {
  std::vector<DicomSeriesChoice> series;
  try {
    series = dicomSeriesChoices(path);
  } catch (const Error&) {
    return {};  // not a readable DICOM folder: the reader's own error is reported
  }
  // A remembered series that has gone is asked about even when one is left: a different
  // series than the project or Recent entry named is opened only when the user says so.
  if (series.size() < (gone.isEmpty() ? 2u : 1u)) return {};
  QStringList labels;
  for (const auto& c : series) labels << c.label;
  int chosen = -1;
  if (seriesChooser_) {
    chosen = seriesChooser_(labels);
  } else if (interactive_) {
    bool ok = false;
    const QString question =
        gone.isEmpty() ? QString("%1 holds %2 series. Open which one?").arg(path).arg(series.size())
                       : QString("%1: the series %2 remembered for this folder is no longer in it; open which one?").arg(path, gone);
    const QString item = QInputDialog::getItem(this, "Open DICOM Folder", question, labels, 0, false, &ok);
    if (ok) chosen = int(labels.indexOf(item));
  }
  return chosen >= 0 && chosen < int(series.size()) ? series[std::size_t(chosen)].uid : QString();
}

namespace {
std::vector<VdbGridInfo> readableGrids(const QString& path) {
  std::vector<VdbGridInfo> floats;
  for (auto& g : listVdbGrids(path.toStdString()))
    if (g.readable) floats.push_back(std::move(g));
  return floats;
}

QStringList gridLabels(const std::vector<VdbGridInfo>& floats) {
  QStringList labels;
  for (const auto& g : floats)
    labels << (g.activeVoxels >= 0 ? QString("%1 (%2, %3 active voxels)").arg(qs(g.name), qs(g.valueType)).arg(g.activeVoxels)
                                   : QString("%1 (%2)").arg(qs(g.name), qs(g.valueType)));
  return labels;
}
}  // namespace

int MainWindow::askVdbGrid(const QStringList& labels, const QString& question, int fallback) {
  if (gridChooser_) return gridChooser_(labels);
  if (!interactive_) return fallback;
  bool ok = false;
  const QString item = QInputDialog::getItem(this, "Open OpenVDB File", question, labels, 0, false, &ok);
  return ok ? int(labels.indexOf(item)) : -1;
}

bool MainWindow::chooseVdbGrid(const QString& path, VolumeReadOptions& options) {
  // A remembered name is read as it is (no listing on every reopen); if it has gone from
  // the file the read fails and reaskIfGone asks again.
  if (!options.vdbGridName.empty() || fileExtension(path.toStdString()) != ".vdb") return true;
  const std::vector<VdbGridInfo> floats = readableGrids(path);
  if (floats.size() < 2) return true;  // one float grid (or none: the reader says so)
  // Not interactive and no chooser: the reader's default, the first float grid.
  const int chosen = askVdbGrid(gridLabels(floats), QString("%1 holds %2 float grids. Open which one?").arg(path).arg(floats.size()), 0);
  if (chosen < 0 || chosen >= int(floats.size())) return false;
  // Recorded by name, so projects, autosaves and Open Recent reopen this grid.
  options.vdbGridName = floats[std::size_t(chosen)].name;
  return true;
}

MainWindow::Reask MainWindow::reaskIfGone(const QString& path, VolumeReadOptions& options, QString& notice) {
  if (!options.vdbGridName.empty() && fileExtension(path.toStdString()) == ".vdb") {
    std::vector<VdbGridInfo> floats;
    try {
      floats = readableGrids(path);
    } catch (const Error&) {
      return Reask::NotGone;  // unreadable now: the reader's error stands
    }
    const bool present = std::any_of(floats.begin(), floats.end(), [&](const VdbGridInfo& g) { return g.name == options.vdbGridName; });
    // Not interactive and no chooser: the reader's single error, which lists the grids the
    // file holds (silently opening another grid would change the user's data).
    if (present || floats.empty() || (!gridChooser_ && !interactive_)) return Reask::NotGone;
    notice = QString("the grid '%1' remembered for this file is no longer in it").arg(qs(options.vdbGridName));
    const QString question = QString("%1: %2; open which one?").arg(path, notice);
    statusBar()->showMessage(question, 10000);
    const int chosen = askVdbGrid(gridLabels(floats), question, -1);
    if (chosen < 0 || chosen >= int(floats.size())) return Reask::Cancelled;
    options.vdbGridName = floats[std::size_t(chosen)].name;
    return Reask::Chosen;
  }
  if (!options.dicomSeriesUid.empty() && QFileInfo(path).isDir()) {
    std::vector<DicomSeriesChoice> series;
    try {
      series = dicomSeriesChoices(path);
    } catch (const Error&) {
      return Reask::NotGone;
    }
    const QString uid = qs(options.dicomSeriesUid);
    const bool present = std::any_of(series.begin(), series.end(), [&](const DicomSeriesChoice& c) { return c.uid == uid; });
    if (present || series.empty() || (!seriesChooser_ && !interactive_)) return Reask::NotGone;
    notice = QString("the series %1 remembered for this folder is no longer in it").arg(uid);
    statusBar()->showMessage(QString("%1: %2; open which one?").arg(path, notice), 10000);
    const QString chosen = chooseDicomSeries(path, uid);
    if (chosen.isEmpty()) return Reask::Cancelled;
    options.dicomSeriesUid = chosen.toStdString();
    return Reask::Chosen;
  }
  return Reask::NotGone;
}

bool MainWindow::openSegyWithOptions(const QString& path) {
  VolumeReadOptions o;
  if (interactive_) {
    SegyOptionsDialog dialog(o, this);
    if (dialog.exec() != QDialog::Accepted) return false;
    o = dialog.options();
  }
  return openVolume(path, o);
}

bool MainWindow::openVolume(const QString& path, const VolumeReadOptions& options) {
  if (isRunning()) {
    reportError("Wait for the run to finish (or cancel it) before opening a volume.");
    return false;
  }
  try {
    // A .vdb with several float grids: ask which one first (nothing changes on cancel).
    VolumeReadOptions o = options;
    if (!chooseVdbGrid(path, o)) {
      reportError(QString("Cannot open %1: it holds several float grids and none was chosen").arg(path));
      return false;
    }
    QApplication::setOverrideCursor(Qt::WaitCursor);
    Volume v = readVolume(path.toStdString(), o);
    QApplication::restoreOverrideCursor();
    addVolume(std::move(v), path, QFileInfo(path).fileName());
    volumes_.back()->readOptions = o;  // projects, autosaves and Open Recent reopen it the same way
    addRecent(path, o);
    markDirty();
    // The next steps, so a first-time user is not left with the start-up hint.
    const auto& d = targetVolume()->dims();
    statusBar()->showMessage(QString("Opened %1 (%2 x %3 x %4). Next: set the Target Voxel Range, then Paint Initial "
                                     "Bounding Mesh (Ctrl+P) or Basis from Volume Box (Ctrl+B), then Run (Ctrl+R).")
                                 .arg(QFileInfo(path).fileName()).arg(d.nx).arg(d.ny).arg(d.nz));
    return true;
  } catch (const Error& e) {
    QApplication::restoreOverrideCursor();
    const QString what = QString::fromUtf8(e.what());
    // A remembered grid or series (Open Recent) that has gone: ask again (review s3, 4).
    VolumeReadOptions again = options;
    QString notice;
    switch (reaskIfGone(path, again, notice)) {
      case Reask::Chosen:
        return openVolume(path, again);  // success records the answer in readOptions and Recent
      case Reask::Cancelled:
        reportError(QString("Cannot open %1: %2 and none was chosen").arg(path, notice));
        return false;
      case Reask::NotGone:
        break;
    }
    // A DICOM folder with several series: ask which one instead of failing (audit 8).
    if (options.dicomSeriesUid.empty() && QFileInfo(path).isDir()) {
      std::size_t seriesCount = 0;
      try {
        seriesCount = dicomSeriesChoices(path).size();
      } catch (const Error&) {
      }
      if (seriesCount > 1) {
        if (const QString uid = chooseDicomSeries(path); !uid.isEmpty()) {
          VolumeReadOptions o = options;
          o.dicomSeriesUid = uid.toStdString();
          return openVolume(path, o);
        }
        reportError(QString("Cannot open %1: it holds %2 series and none was chosen").arg(path).arg(seriesCount));
        return false;
      }
    }
    const bool segy = path.endsWith(".sgy", Qt::CaseInsensitive) || path.endsWith(".segy", Qt::CaseInsensitive);
    reportError(QString("Cannot open %1: %2%3").arg(path, what,
                                                     segy ? " (File > Open SEG-Y with Options... sets the inline/crossline header bytes)"
                                                          : ""));
    return false;
  }
}

void MainWindow::addVolume(Volume volume, const QString& path, const QString& name) {
  auto e = std::make_unique<VolumeEntry>();
  e->volume = std::move(volume);
  e->path = path;
  e->name = name;
  e->hist = computeHistogram(e->volume, 256);
  // Default display: seismic amplitudes blue-white-red symmetric about 0, else grey 1-99%.
  const double q01 = e->hist.quantile(0.01), q99 = e->hist.quantile(0.99);
  if (e->volume.isSeismic) {
    const double a = std::max(std::abs(q01), std::abs(q99));
    e->cmap = Colormap::Seismic;
    e->clipLo = -a;
    e->clipHi = a;
  } else {
    e->cmap = Colormap::Gray;
    e->clipLo = q01;
    e->clipHi = q99 > q01 ? q99 : e->hist.hi;
  }
  e->slice = {int(e->volume.nx() / 2), int(e->volume.ny() / 2), int(e->volume.nz() / 2)};
  {
    QSignalBlocker b(dataList_);
    e->item = new QTreeWidgetItem(volumesRoot_, QStringList(name));
    e->item->setFlags(Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsUserCheckable);
    e->item->setCheckState(0, Qt::Checked);
    e->item->setData(0, kKindRole, 1);
    e->item->setData(0, kIdRole, int(volumes_.size()));
    const auto& d = e->volume.dims();
    e->item->setToolTip(0, QString("%1\n%2 x %3 x %4 %5 voxels, %6").arg(path).arg(d.nx).arg(d.ny).arg(d.nz)
                               .arg(voxelTypeName(e->volume.type()), qs(e->volume.format)));
  }
  volumes_.push_back(std::move(e));
  setTarget(int(volumes_.size()) - 1);
  dataList_->setCurrentItem(volumes_.back()->item);
  view_->setSeismicCamera(volumes_.back()->volume.isSeismic);
  view_->resetCamera();
  emit volumeLoaded();
}

void MainWindow::setTarget(int index) {
  if (index < 0 || index >= int(volumes_.size())) return;
  if (index == target_) return;
  resetSession();
  if (auto* b = meshByKind(MeshKind::Basis)) removeMeshEntry(b->uid);
  panel_->setBasisAvailable(false, "No bounding mesh");
  target_ = index;
  auto& v = *volumes_[std::size_t(index)];
  for (auto& other : volumes_) {
    QFont f = other->item->font(0);
    f.setItalic(other.get() == &v);
    other->item->setFont(0, f);
  }
  view_->setVolume(v.volume);
  applyVolumeDisplay(v);
  panel_->setHistogram(v.hist);
  const auto& d = v.volume.dims();
  volumeStatus_->setText(QString("%1  |  %2 x %3 x %4 %5").arg(v.name).arg(d.nx).arg(d.ny).arg(d.nz)
                             .arg(voxelTypeName(v.volume.type())));
  volumeStatus_->show();
}

const Volume* MainWindow::targetVolume() const {
  return target_ >= 0 ? &volumes_[std::size_t(target_)]->volume : nullptr;
}

const VolumeReadOptions* MainWindow::targetReadOptions() const {
  return target_ >= 0 ? &volumes_[std::size_t(target_)]->readOptions : nullptr;
}

void MainWindow::applyVolumeDisplay(VolumeEntry& v) {
  if (&v != volumes_[std::size_t(target_)].get()) return;  // slices show the target volume
  view_->setColormap(v.cmap, v.clipLo, v.clipHi);
  for (int a = 0; a < 3; ++a) {
    view_->setSliceIndex(a, v.slice[std::size_t(a)]);
    view_->setSliceVisible(a, v.visible && v.sliceOn[std::size_t(a)]);
    const auto& ax = v.volume.axes()[std::size_t(a)];
    if (sliceLabels_[a] && selectedVolume() == &v)
      sliceLabels_[a]->setText(QString("%1 %2%3").arg(qs(ax.name)).arg(ax.toSurvey(v.slice[std::size_t(a)]), 0, 'g', 6)
                                   .arg(ax.unit.empty() ? QString() : " " + qs(ax.unit)));
  }
}

MainWindow::VolumeEntry* MainWindow::selectedVolume() const {
  auto* it = dataList_->currentItem();
  if (!it || it->data(0, kKindRole).toInt() != 1) return nullptr;
  const int i = it->data(0, kIdRole).toInt();
  return i >= 0 && i < int(volumes_.size()) ? volumes_[std::size_t(i)].get() : nullptr;
}

void MainWindow::showVolumeOptions(VolumeEntry& v) {
  QSignalBlocker b1(cmapCombo_), b2(clipLo_), b3(clipHi_);
  cmapCombo_->setCurrentIndex(int(v.cmap));
  const double span = std::max(1e-9, v.hist.hi - v.hist.lo);
  const double step = std::pow(10.0, std::floor(std::log10(span)) - 2);
  for (auto* s : {clipLo_, clipHi_}) s->setSingleStep(step);
  clipLo_->setValue(v.clipLo);
  clipHi_->setValue(v.clipHi);
  const std::int64_t n[3] = {v.volume.nx(), v.volume.ny(), v.volume.nz()};
  for (int a = 0; a < 3; ++a) {
    QSignalBlocker bs(sliceSliders_[a]), bc(sliceChecks_[a]);
    sliceSliders_[a]->setRange(0, int(n[a] - 1));
    sliceSliders_[a]->setValue(v.slice[std::size_t(a)]);
    sliceChecks_[a]->setChecked(v.sliceOn[std::size_t(a)]);
  }
  optionsStack_->setCurrentIndex(1);
  applyVolumeDisplay(v);
}

// ---------------------------------------------------------------- meshes
MainWindow::MeshEntry* MainWindow::addMeshEntry(MeshKind kind, TriMesh mesh, const glm::dmat4& toWorld,
                                                const QString& name, const QString& path, QColor color) {
  auto e = std::make_unique<MeshEntry>();
  e->kind = kind;
  e->uid = nextUid_++;
  e->name = name;
  e->path = path;
  e->mesh = std::move(mesh);
  e->toWorld = toWorld;
  e->color = color;
  e->viewId = view_->addMesh(e->mesh, toWorld, color);
  {
    QSignalBlocker b(dataList_);
    QTreeWidgetItem* root = kind == MeshKind::ZGrid ? zgridsRoot_ : kind == MeshKind::Basis && basisCellSize_ > 0 ? paintRoot_ : meshesRoot_;
    e->item = new QTreeWidgetItem(root, QStringList(name));
    e->item->setFlags(Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsUserCheckable);
    e->item->setCheckState(0, Qt::Checked);
    e->item->setData(0, kKindRole, 2);
    e->item->setData(0, kIdRole, e->uid);
    e->item->setToolTip(0, QString("%1 vertices, %2 triangles").arg(e->mesh.vertexCount()).arg(e->mesh.triangleCount()));
  }
  meshes_.push_back(std::move(e));
  refreshDistanceTargets();
  return meshes_.back().get();
}

void MainWindow::removeMeshEntry(int uid) {
  for (auto it = meshes_.begin(); it != meshes_.end(); ++it) {
    if ((*it)->uid != uid) continue;
    view_->removeMesh((*it)->viewId);
    {
      QSignalBlocker b(dataList_);
      delete (*it)->item;
    }
    meshes_.erase(it);
    for (auto& m : meshes_)
      if (m->distanceTo == uid) {
        m->distanceTo = 0;
        refreshMeshColours(*m);
      }
    refreshDistanceTargets();
    onSelectionChanged();
    return;
  }
}

MainWindow::MeshEntry* MainWindow::meshByKind(MeshKind kind) const {
  for (auto& m : meshes_)
    if (m->kind == kind) return m.get();
  return nullptr;
}

MainWindow::MeshEntry* MainWindow::meshByUid(int uid) const {
  for (auto& m : meshes_)
    if (m->uid == uid) return m.get();
  return nullptr;
}

MainWindow::MeshEntry* MainWindow::selectedMesh() const {
  auto* it = dataList_->currentItem();
  if (!it || it->data(0, kKindRole).toInt() != 2) return nullptr;
  return meshByUid(it->data(0, kIdRole).toInt());
}

int MainWindow::wrappedMeshViewId() const {
  auto* m = meshByKind(MeshKind::Wrapped);
  return m ? m->viewId : 0;
}

int MainWindow::basisMeshViewId() const {
  auto* m = meshByKind(MeshKind::Basis);
  return m ? m->viewId : 0;
}

const TriMesh* MainWindow::basisMesh() const {
  auto* m = meshByKind(MeshKind::Basis);
  return m ? &m->mesh : nullptr;
}

int MainWindow::importedMeshViewId(const QString& path) const {
  for (auto& m : meshes_)
    if ((m->kind == MeshKind::Imported || m->kind == MeshKind::ZGrid) && m->path == path) return m->viewId;
  return 0;
}

std::optional<glm::dvec3> MainWindow::shownMeshCentre() const {
  const MeshEntry* m = meshByKind(MeshKind::Wrapped);
  if (!m) m = meshByKind(MeshKind::Basis);
  if (!m || m->mesh.positions.empty()) return std::nullopt;
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const auto& p : m->mesh.positions) {
    const glm::dvec3 w(m->toWorld * glm::dvec4(glm::dvec3(p), 1.0));
    lo = glm::min(lo, w);
    hi = glm::max(hi, w);
  }
  return (lo + hi) * 0.5;
}

void MainWindow::setHighlightFixed(bool on) {
  if (auto* m = meshByKind(MeshKind::Wrapped)) {
    m->highlightFixed = on;
    refreshMeshColours(*m);
    onSelectionChanged();
  }
}

void MainWindow::setSlicePositions(int i, int j, int k) {
  if (target_ < 0) return;
  auto& v = *volumes_[std::size_t(target_)];
  const int idx[3] = {i, j, k};
  for (int a = 0; a < 3; ++a) {
    v.sliceOn[std::size_t(a)] = idx[a] >= 0;
    if (idx[a] >= 0) v.slice[std::size_t(a)] = idx[a];
  }
  if (selectedVolume() == &v) showVolumeOptions(v);
  else applyVolumeDisplay(v);
}

void MainWindow::setDistanceToBasis(bool on) {
  auto* w = meshByKind(MeshKind::Wrapped);
  auto* b = meshByKind(MeshKind::Basis);
  if (!w || !b) return;
  w->distanceTo = on ? b->uid : 0;
  refreshMeshColours(*w);
  onSelectionChanged();
}

void MainWindow::setShowIntersections(bool on) {
  if (auto* m = meshByKind(MeshKind::Wrapped)) {
    m->showIntersections = on;
    refreshMeshColours(*m);
    onSelectionChanged();
  }
}

void MainWindow::refreshDistanceTargets() {
  auto* m = selectedMesh();
  QSignalBlocker b(distanceCombo_);
  distanceCombo_->clear();
  distanceCombo_->addItem("(none)", 0);
  for (auto& other : meshes_)
    if (!m || other->uid != m->uid) distanceCombo_->addItem(other->name, other->uid);
  if (m) distanceCombo_->setCurrentIndex(std::max(0, distanceCombo_->findData(m->distanceTo)));
}

// Vertex colours by priority: distance colouring, else fixed-vertex highlighting (C.6.2).
void MainWindow::refreshMeshColours(MeshEntry& m) {
  if (MeshEntry* ref = m.distanceTo ? meshByUid(m.distanceTo) : nullptr) {
    std::vector<float> d = meshDistance(m.mesh, m.toWorld, ref->mesh, ref->toWorld);
    float hi = 0.0f;
    for (float x : d) hi = std::max(hi, x);
    view_->setMeshScalars(m.viewId, d, 0.0, std::max(1e-6f, hi), "Distance to\n" + ref->name.toStdString());
  } else if (m.highlightFixed && m.kind == MeshKind::Wrapped && session_) {
    const auto states = session_->statesAt(std::size_t(std::clamp(panel_->currentStep(), 0, int(session_->stepCount()) - 1)));
    std::vector<std::uint8_t> rgb(states.size() * 3);
    const QColor base = m.color;
    for (std::size_t i = 0; i < states.size(); ++i) {
      QColor c = states[i] == VertexState::Fixed ? QColor(255, 150, 150)  // light red: fixed
                 : states[i] == VertexState::FixedSharp ? QColor(150, 0, 0)  // dark red: sharp
                                                        : base;
      rgb[3 * i] = std::uint8_t(c.red());
      rgb[3 * i + 1] = std::uint8_t(c.green());
      rgb[3 * i + 2] = std::uint8_t(c.blue());
    }
    view_->setMeshVertexColors(m.viewId, rgb);
  } else {
    view_->setMeshVertexColors(m.viewId, {});
    view_->setMeshScalars(m.viewId, {}, 0, 0, "");
  }
  if (m.showIntersections) {
    try {
      const auto tris = findSelfIntersections(m.mesh);
      view_->setMeshHighlightedTriangles(m.viewId, tris);
      statusBar()->showMessage(QString("%1: %2 self-intersecting triangles").arg(m.name).arg(tris.size()), 5000);
    } catch (const Error& e) {
      reportError(e.what());
    }
  } else {
    view_->setMeshHighlightedTriangles(m.viewId, {});
  }
}

void MainWindow::onSelectionChanged() {
  if (auto* v = selectedVolume()) {
    // The run's result belongs to the current target: keep it while running.
    showVolumeOptions(*v);
    const int idx = int(std::find_if(volumes_.begin(), volumes_.end(), [v](auto& p) { return p.get() == v; }) - volumes_.begin());
    if (idx != target_ && !isRunning()) {
      setTarget(idx);
      showVolumeOptions(*v);
    }
  } else if (auto* m = selectedMesh()) {
    QSignalBlocker b1(wireframeCheck_), b2(fixedCheck_), b3(intersectCheck_), b4(opacitySpin_), b5(specularSpin_);
    wireframeCheck_->setChecked(m->wireframe);
    opacitySpin_->setValue(m->opacity);
    specularSpin_->setValue(m->specular);
    fixedCheck_->setChecked(m->highlightFixed);
    fixedCheck_->setEnabled(m->kind == MeshKind::Wrapped);
    intersectCheck_->setChecked(m->showIntersections);
    meshInfo_->setText(QString("<b>%1</b><br>%2 vertices, %3 triangles").arg(m->name.toHtmlEscaped())
                           .arg(m->mesh.vertexCount()).arg(m->mesh.triangleCount()));
    refreshDistanceTargets();
    optionsStack_->setCurrentIndex(2);
  } else {
    optionsStack_->setCurrentIndex(0);
  }
}

void MainWindow::onItemChanged(QTreeWidgetItem* item, int) {
  const bool on = item->checkState(0) == Qt::Checked;
  if (item->data(0, kKindRole).toInt() == 1) {
    const int i = item->data(0, kIdRole).toInt();
    if (i >= 0 && i < int(volumes_.size()) && volumes_[std::size_t(i)]->visible != on) {
      volumes_[std::size_t(i)]->visible = on;
      if (i == target_) applyVolumeDisplay(*volumes_[std::size_t(i)]);
      markDirty();  // the ticks are saved in projects
    }
  } else if (auto* m = meshByUid(item->data(0, kIdRole).toInt()); m && m->visible != on) {
    m->visible = on;
    view_->setMeshVisible(m->viewId, on);
    markDirty();
  }
}

bool MainWindow::removeSelectedItem() {
  const MeshEntry* m = selectedMesh();
  if (!m || (m->kind != MeshKind::Imported && m->kind != MeshKind::ZGrid)) {
    reportError(m ? QString("%1 belongs to the process: change the basis or run again instead of removing it.").arg(m->name)
                  : QString("Select an imported mesh or Z-grid in the Data List to remove it."));
    return false;
  }
  const QString name = m->name;
  removeMeshEntry(m->uid);
  markDirty();
  statusBar()->showMessage("Removed " + name + " from the Data List (the file is unchanged)", 8000);
  return true;
}

bool MainWindow::importMesh(const QString& path) {
  const Volume* t = targetVolume();
  if (!t) {
    reportError("Open a target volume first: meshes are placed in its space.");
    return false;
  }
  try {
    // The target's vertical convention (a Petrel TSurf's ZPOSITIVE Elevation), as the CLI reads it.
    TriMesh m = readMesh(path.toStdString(), t->indexToWorld(), meshFileOptionsFor(*t));
    addMeshEntry(MeshKind::Imported, m, t->indexToWorld(), QFileInfo(path).fileName(), path,
                 nextMeshColor(int(meshes_.size())));
    addRecent(path);
    markDirty();
    if (panel_->mode() == ProcessMode::Draping) {
      // The draping Initial Surface, as `surfwrap drape --surface MESH` takes it: one vertex
      // per column, wound to face the drape direction (issue 5 item 2, C.4.2).
      try {
        std::string what;
        TriMesh surface = drapingSurfaceFromMesh(m, *t, panel_->raiseMesh(), &what);
        setBasis(surface, 0, "Initial surface: " + QFileInfo(path).fileName() + " (" + qs(what) + ")");
      } catch (const Error& e) {
        reportError(QString("%1 cannot be the initial surface: %2").arg(QFileInfo(path).fileName(), e.what()));
      }
    } else if (!meshByKind(MeshKind::Basis)) {
      // An imported mesh can serve as the bounding mesh.
      setBasis(m, 0, "Basis: " + QFileInfo(path).fileName());
    }
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot import %1: %2").arg(path, e.what()));
    return false;
  }
}

bool MainWindow::importZGrid(const QString& path) {
  const Volume* t = targetVolume();
  if (!t) {
    reportError("Open a target volume first: Z-grids are read onto its columns.");
    return false;
  }
  try {
    ZGrid z = readZGrid(path.toStdString(), *t);
    TriMesh m = zgridToMesh(z, panel_->raiseMesh());
    addMeshEntry(MeshKind::ZGrid, m, t->indexToWorld(), QFileInfo(path).fileName(), path, QColor(120, 200, 120));
    addRecent(path);
    if (panel_->mode() == ProcessMode::Draping) setBasis(m, 0, "Initial surface: " + QFileInfo(path).fileName());
    markDirty();
    return true;
  } catch (const Error& e) {
    reportError(QString("Cannot import %1: %2").arg(path, e.what()));
    return false;
  }
}

// ---------------------------------------------------------------- process
void MainWindow::resetSession() {
  if (isRunning()) return;
  session_.reset();
  tightenFrom_.clear();
  if (auto* w = meshByKind(MeshKind::Wrapped)) removeMeshEntry(w->uid);
  panel_->clearSteps();
}

void MainWindow::setBasis(const TriMesh& mesh, int cellSize, const QString& description) {
  if (isRunning()) return;
  resetSession();
  if (auto* b = meshByKind(MeshKind::Basis)) removeMeshEntry(b->uid);
  const Volume* t = targetVolume();
  basisCellSize_ = cellSize;
  paintedCells_.clear();  // callers that have paint set it after this
  const bool wrap = panel_->mode() == ProcessMode::Wrapping;
  auto* e = addMeshEntry(MeshKind::Basis, mesh, t ? t->indexToWorld() : glm::dmat4(1.0),
                         wrap ? "Bounding Mesh" : "Initial Surface", {}, QColor(120, 170, 255));
  e->wireframe = true;
  view_->setMeshWireframe(e->viewId, true);
  panel_->setBasisAvailable(true, QString("%1\n%2 vertices, %3 triangles").arg(description)
                                      .arg(mesh.vertexCount()).arg(mesh.triangleCount()));
  markDirty();
}

bool MainWindow::basisFromBox() {
  const Volume* t = targetVolume();
  if (!t) {
    reportError("Open a target volume first.");
    return false;
  }
  try {
    if (panel_->mode() == ProcessMode::Wrapping) {
      float spacing = 0;
      TriMesh m = volumeBoxBasis(*t, &spacing);
      setBasis(m, 0, QString("Volume box, vertex spacing %1 voxels").arg(spacing));
      // The box is far from any target: without the fold guard its edges fold while contracting.
      DeformParams p = panel_->params();
      if (!p.foldGuard()) {
        panel_->setParams(p.enableFoldGuard());
        statusBar()->showMessage("Prevent Folding switched on for the volume box basis", 8000);
      }
    } else {
      const int stride = int(std::max<std::int64_t>(1, std::int64_t(std::ceil(std::sqrt(double(t->nx() * t->ny()) / 40000.0)))));
      TriMesh m = flatDrapeSurface(*t, 1.0f, stride, panel_->raiseMesh());
      setBasis(m, 0, QString("Flat surface at the volume top, every %1 column(s)").arg(stride));
    }
    return true;
  } catch (const Error& e) {
    reportError(e.what());
    return false;
  }
}

bool MainWindow::startRun() {
  if (isRunning()) return false;
  const Volume* t = targetVolume();
  const MeshEntry* basis = meshByKind(MeshKind::Basis);
  if (!t || !basis) {
    reportError(!t ? "Open a target volume first." : "Create a bounding mesh first (Paint, or Basis from Volume Box).");
    return false;
  }
  auto job = std::make_shared<RunJob>();
  try {
    job->classifier = panel_->classifier();
    job->params = panel_->params();
    job->params.validate();
  } catch (const Error& e) {
    reportError(e.what());
    return false;
  }
  // A range that selects nothing (e.g. the 0..0 of a freshly opened volume) would let the
  // mesh collapse for the whole step limit: refuse with the values the volume holds.
  const Histogram& hist = volumes_[std::size_t(target_)]->hist;
  if (!rangeMaySelect(hist, job->classifier.first()) &&
      !(job->classifier.second() && rangeMaySelect(hist, *job->classifier.second()))) {
    reportError(QString("The Target Voxel Range selects no voxel of %1 (its values are %2 .. %3): set it first; the "
                        "histogram under the range boxes shows the values.")
                    .arg(volumes_[std::size_t(target_)]->name)
                    .arg(hist.lo, 0, 'g', 6)
                    .arg(hist.hi, 0, 'g', 6));
    return false;
  }
  job->basis = basis->mesh;
  if (panel_->mode() == ProcessMode::Draping) {
    // As `surfwrap drape`: normals face the drape direction (down, or up with Raise Mesh)
    // and the sheet moves along +normal, so Snap Down applies to a downward drape. Done at
    // Run so toggling Raise Mesh after choosing the surface (or an old project) still works.
    try {
      orientForDraping(job->basis, panel_->raiseMesh());
    } catch (const Error& e) {
      reportError(QString("The initial surface cannot be draped: %1").arg(e.what()));
      return false;
    }
  }
  resetSession();
  sessionVolume_ = *t;  // shares the voxels; the session references this member
  job->volume = &sessionVolume_;
  job->progress.panel = panel_;
  job_ = job;
  panel_->setRunning(true);
  statusBar()->showMessage("Pre-processing...");
  RunJob* raw = job.get();
  runThread_ = QThread::create([raw] {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      raw->session = std::make_unique<WrapSession>(raw->basis, *raw->volume, raw->classifier, raw->params);
      raw->summary = raw->session->run(&raw->progress);
    } catch (const CancelledError&) {
      raw->cancelled = true;  // the steps computed so far stay in the session
    } catch (const std::exception& e) {
      raw->error = QString::fromUtf8(e.what());
      raw->session.reset();
    }
    raw->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  connect(runThread_, &QThread::finished, this, &MainWindow::onRunThreadFinished);
  runThread_->start();
  return true;
}

void MainWindow::cancelRun() {
  if (job_ && isRunning()) job_->progress.cancel();
}

void MainWindow::onRunThreadFinished() {
  runThread_->deleteLater();
  runThread_ = nullptr;
  auto job = std::move(job_);
  panel_->setRunning(false);
  if (!job->error.isEmpty() || !job->session || job->session->stepCount() == 0) {
    reportError("Run failed: " + (job->error.isEmpty() ? QString("no steps computed") : job->error));
    pendingStep_ = -1;
    restored_ = {};
    emit runFinished(false);
    return;
  }
  session_ = std::move(job->session);
  const int count = int(session_->stepCount());
  std::vector<StepStats> stats;
  stats.reserve(std::size_t(count));
  for (int i = 0; i < count; ++i) stats.push_back(session_->statsAt(std::size_t(i)));
  TriMesh shown = session_->meshAt(std::size_t(count - 1));
  const Volume* t = targetVolume();
  auto* w = addMeshEntry(MeshKind::Wrapped, std::move(shown), t->indexToWorld(),
                         panel_->mode() == ProcessMode::Wrapping ? "Wrapped Mesh" : "Draped Surface", {},
                         QColor(240, 200, 80));
  if (auto* b = meshByKind(MeshKind::Basis)) {  // the result replaces the basis in the view
    b->item->setCheckState(0, Qt::Unchecked);
  }
  int step = count - 1;
  // Project restore: replay Tighten Mesh clicks, then show the saved step.
  for (auto from : pendingTighten_) {
    if (from < 0 || from >= std::int64_t(session_->stepCount())) break;
    session_->tighten(std::size_t(from));
    tightenFrom_.push_back(from);
  }
  pendingTighten_.clear();
  if (!tightenFrom_.empty()) {
    stats.clear();
    for (std::size_t i = 0; i < session_->stepCount(); ++i) stats.push_back(session_->statsAt(i));
    step = int(session_->stepCount()) - 1;
  }
  if (pendingStep_ >= 0) step = int(std::min<std::int64_t>(pendingStep_, std::int64_t(session_->stepCount()) - 1));
  pendingStep_ = -1;
  panel_->setSteps(int(session_->stepCount()), step, std::move(stats));
  onStepChanged(step);
  if (restored_.waitingForRun) {
    // Project restore: the result and the basis as they were shown when it was saved.
    restoreMeshDisplay(*w, restored_.wrapped, "wrapped");
    if (auto* b = meshByKind(MeshKind::Basis); b && restored_.basis.visible) {
      MeshDisplay tick;
      tick.visible = restored_.basis.visible;
      restoreMeshDisplay(*b, tick, "basis");
    }
    resolveRestoredDistances();
    restored_ = {};
  }
  dataList_->setCurrentItem(w->item);
  QString msg = job->cancelled ? QString("Cancelled: %1 steps kept").arg(count - 1)
                               : QString("Run: %1 steps in %2 s, %3% vertices fixed%4")
                                     .arg(job->summary.stepsComputed)
                                     .arg(job->seconds, 0, 'f', 2)
                                     .arg(job->summary.fixedFraction * 100.0, 0, 'f', 1)
                                     .arg(job->summary.converged ? ", converged" : "");
  if (session_->startedInsideTarget() > 0)
    msg += QString("; warning: %1 basis vertices started on target voxels").arg(session_->startedInsideTarget());
  if (job->summary.guardStalledAt > 0) {
    msg += QString("; warning: from step %1 on, Prevent Intersections sent back over half the vertices in every step "
                   "(the mesh stalled): run without it, or from a basis nearer the target")
               .arg(job->summary.guardStalledAt);
    // The thesis radius (1.1 x the basis' mean edge) is what stalls a contracting mesh.
    if (!job->params.localGuardRadius)
      msg += "; or switch on Local Guard Radius, which lets a contracting mesh go on";
  }
  statusBar()->showMessage(msg, 15000);
  if (job->summary.outOfMemory)  // the steps before stay on the slider (WrapSession::run)
    reportError(QString("Memory ran out in step %1: the run stopped there. The %2 steps computed before it are kept; "
                        "close other data or lower Max Steps to run further.")
                    .arg(job->summary.stepsComputed + 1)
                    .arg(job->summary.stepsComputed));
  markDirty();
  autosaveNow();
  emit runFinished(!job->cancelled);
}

void MainWindow::onStepChanged(int step) {
  auto* w = meshByKind(MeshKind::Wrapped);
  if (!session_ || !w || step < 0 || step >= int(session_->stepCount())) return;
  // Scrubbing shows cached states only: copy positions into the VTK points, no recomputation.
  view_->requestTimedFrame();
  session_->positionsAt(std::size_t(step), w->mesh.positions);
  view_->setMeshPositions(w->viewId, w->mesh.positions);
  if (w->highlightFixed || w->showIntersections || w->distanceTo) refreshMeshColours(*w);
  for (auto& m : meshes_)  // meshes coloured by distance to the wrapped mesh follow it
    if (m.get() != w && m->distanceTo == w->uid) refreshMeshColours(*m);
}

bool MainWindow::tighten() {
  if (!session_ || isRunning()) return false;
  try {
    const int from = panel_->currentStep();
    const std::size_t idx = session_->tighten(std::size_t(from));
    tightenFrom_.push_back(from);
    std::vector<StepStats> stats;
    for (std::size_t i = 0; i < session_->stepCount(); ++i) stats.push_back(session_->statsAt(i));
    panel_->setSteps(int(session_->stepCount()), int(idx), std::move(stats));
    onStepChanged(int(idx));
    markDirty();
    return true;
  } catch (const Error& e) {
    // Out of memory while storing the result leaves the session at the step it started from
    // (WrapSession::tighten): the slider follows what the session holds.
    const int count = int(session_->stepCount());
    if (count != panel_->stepCount()) {
      std::vector<StepStats> stats;
      for (int i = 0; i < count; ++i) stats.push_back(session_->statsAt(std::size_t(i)));
      panel_->setSteps(count, count - 1, std::move(stats));
      onStepChanged(count - 1);
      markDirty();
    }
    reportError(e.what());
    return false;
  }
}

void MainWindow::closeEvent(QCloseEvent* e) {
  if (!maybeSave()) {
    e->ignore();
    return;
  }
  if (isRunning()) {
    job_->progress.cancel();
    runThread_->wait();
  }
  saveSettings();
  removeAutosave();  // a clean quit: nothing to recover
  e->accept();
}

void MainWindow::dragEnterEvent(QDragEnterEvent* e) {
  if (e->mimeData()->hasUrls()) e->acceptProposedAction();
}

void MainWindow::dropEvent(QDropEvent* e) {
  for (const QUrl& u : e->mimeData()->urls())
    if (u.isLocalFile()) openAny(u.toLocalFile());
  e->acceptProposedAction();
}

QImage MainWindow::composeScreenshot() {
  QImage img = grab().toImage().convertToFormat(QImage::Format_RGB32);
  const QImage frame = view_->renderToImage();
  QPainter p(&img);
  const QPoint at = view_->mapTo(this, QPoint(0, 0));
  p.drawImage(QRect(at, view_->size()), frame);
  return img;
}

}  // namespace surfwrap::gui
