#pragma once
// The surfwrap-gui main window (thesis C.1/C.2): Data List with visibility toggles and the
// display options of the selected item, the VTK 3D Display, and the process panel of
// Surface Wrapping / Surface Draping. It only translates user actions into library calls
// (WrapSession, readers/writers, project files); the deformation runs on a worker thread.
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <QColor>
#include <QElapsedTimer>
#include <QImage>
#include <QMainWindow>
#include <QString>
#include <QStringList>

#include <glm/glm.hpp>

#include "surfwrap/core/histogram.h"
#include "surfwrap/core/trimesh.h"
#include "surfwrap/core/volume.h"
#include "surfwrap/deform/wrap_session.h"
#include "surfwrap/io/project_io.h"
#include "surfwrap/io/volume_io.h"

#include "process_panel.h"
#include "scene_view.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QMenu;
class QPushButton;
class QSlider;
class QStackedWidget;
class QThread;
class QTreeWidget;
class QTreeWidgetItem;

class QTimer;
class MeshPainterWindow;

namespace surfwrap::gui {

struct RunJob;

class MainWindow : public QMainWindow {
  Q_OBJECT
public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  /// When false (tests, --screenshot), errors go to stderr and lastError() instead of
  /// dialogs, and quitting never asks about unsaved changes.
  void setInteractive(bool interactive) { interactive_ = interactive; }

  // ---- actions (each returns false and reports the error on failure) ----
  /// "salt-dome", "mr-phantom", ... (makeSynthetic); `size` 0 = the default size, `paintCell`
  /// = cell size of the stand-in paint (the object grown by one cell).
  bool loadDemo(const QString& name, int size = 0, int paintCell = 4);
  bool openVolume(const QString& path, const VolumeReadOptions& options = {});
  /// File > Open SEG-Y with Options...: asks for the inline/crossline bytes (and depth) when
  /// interactive, then opens `path` with them.
  bool openSegyWithOptions(const QString& path);
  /// Picks one of a DICOM folder's series (labels "UID 'description' (N files)", from
  /// listDicomSeries); returns its index or -1 to cancel. Default: a list dialog when
  /// interactive, else cancel.
  void setSeriesChooser(std::function<int(const QStringList& series)> chooser) { seriesChooser_ = std::move(chooser); }
  /// The UID the user picks among the series of DICOM folder `path` (empty: cancelled, or
  /// the folder does not hold several series). With `gone` (a remembered UID the folder no
  /// longer holds) the question says so and is asked even for a single series.
  QString chooseDicomSeries(const QString& path, const QString& gone = {});
  /// Picks one of an OpenVDB file's float/double grids when it holds several (labels
  /// "NAME (TYPE, N active voxels)", from listVdbGrids); returns its index or -1 to cancel.
  /// Default: a list dialog when interactive, else the first float grid (the reader's
  /// default). Also asked (with no default) when a remembered grid has gone from the file.
  void setGridChooser(std::function<int(const QStringList& grids)> chooser) { gridChooser_ = std::move(chooser); }
  /// File > Open Recent, as the menu does it: reopens `path` with the reading options
  /// remembered for it (SEG-Y bytes, DICOM series, VDB grid; none remembered = defaults).
  void openRecent(const QString& path);
  bool importMesh(const QString& path);
  bool importZGrid(const QString& path);
  /// Edit > Remove from Data List (Delete): removes the selected imported mesh or Z-grid;
  /// the basis, the result and volumes belong to the process and are refused with a message.
  bool removeSelectedItem();
  bool basisFromBox();
  /// Opens the Mesh Painter on the target, continuing from the current paint ("Paint Initial
  /// Bounding Mesh...", Ctrl+P); its Done sets the basis. nullptr (error reported) if impossible.
  MeshPainterWindow* openPainter();
  void setBasis(const TriMesh& mesh, int cellSize, const QString& description);
  bool startRun();
  void cancelRun();
  bool isRunning() const { return runThread_ != nullptr; }
  bool tighten();
  bool saveProjectTo(const QString& path);
  bool openProject(const QString& path);
  bool exportMesh(const QString& path);
  bool exportLabels(const QString& path);
  bool exportZGrid(const QString& path);
  /// Help > Keyboard Shortcuts (F1): every menu action with a shortcut, and the 3D view keys (HTML).
  QString shortcutHelpText() const;
  /// The window as shown, with the 3D view (a native GL child that grab() misses) composed in.
  QImage composeScreenshot();

  // ---- state, for tests ----
  ProcessPanel* processPanel() const { return panel_; }
  SceneView* sceneView() const { return view_; }
  const WrapSession* session() const { return session_.get(); }
  int wrappedMeshViewId() const;
  int basisMeshViewId() const;
  /// The bounding mesh / initial surface as shown (nullptr if none).
  const TriMesh* basisMesh() const;
  /// View id of the mesh imported from `path` (0 if none).
  int importedMeshViewId(const QString& path) const;
  const Volume* targetVolume() const;
  /// How the target volume was read (nullptr if there is none).
  const VolumeReadOptions* targetReadOptions() const;
  int volumeCount() const { return int(volumes_.size()); }
  const QString& lastError() const { return lastError_; }
  bool isDirty() const { return dirty_; }
  QTreeWidget* dataList() const { return dataList_; }
  std::size_t paintedCellCount() const { return paintedCells_.size(); }
  /// Cell size (mesh resolution) of the painted basis; 0 if the basis is not from paint.
  int basisCellSize() const { return basisCellSize_; }
  /// Milliseconds from the last steps-slider change to its rendered frame (-1 = none yet).
  double lastScrubMs() const { return lastScrubMs_; }
  /// World-space centre of the wrapped (else basis) mesh's bounding box.
  std::optional<glm::dvec3> shownMeshCentre() const;
  void setHighlightFixed(bool on);
  /// Slice indices of the target volume along i, j, k; a negative index hides that slice.
  void setSlicePositions(int i, int j, int k);
  void setShowIntersections(bool on);
  /// Colours the wrapped mesh by its distance to the basis mesh (or clears it).
  void setDistanceToBasis(bool on);

  // ---- autosave and recovery (issue 8: nothing lost after a crash) ----
  /// Where the autosave goes (default: the user's application data folder; empty = none).
  void setAutosavePath(const QString& path) { autosavePath_ = path; }
  const QString& autosavePath() const { return autosavePath_; }
  /// Seconds between autosaves (default kDefaultAutosaveSeconds = 120; at least 1).
  void setAutosaveInterval(int seconds);
  int autosaveIntervalSeconds() const;
  /// Writes the current work (including paint in an open Mesh Painter) to the autosave file
  /// if anything changed since the last autosave; true if it wrote.
  bool autosaveNow();
  /// True if an autosave from a session that did not close normally exists.
  bool hasRecoverableWork() const;
  /// Opens the autosave as unsaved work (the user saves it under a name); false on failure.
  bool restoreAutosave();
  /// Asks the user whether to restore (interactive) or restores silently (tests). "No" sets
  /// the autosave aside as declinedAutosavePath() instead of deleting it.
  void offerRecovery();
  /// `declined-autosave.swproj` next to the autosave: the last autosave the user declined.
  QString declinedAutosavePath() const;

signals:
  void runFinished(bool ok);
  void volumeLoaded();

protected:
  void closeEvent(QCloseEvent* e) override;
  void dragEnterEvent(QDragEnterEvent* e) override;
  void dropEvent(QDropEvent* e) override;

private:
  struct VolumeEntry {
    Volume volume;
    QString path;   // file path or "demo:NAME"
    VolumeReadOptions readOptions;  // how it was read: saved in projects and autosaves
    QString name;
    Histogram hist;
    Colormap cmap = Colormap::Gray;
    double clipLo = 0, clipHi = 1;
    std::array<bool, 3> sliceOn{true, true, true};
    std::array<int, 3> slice{0, 0, 0};
    bool visible = true;
    QTreeWidgetItem* item = nullptr;
  };
  enum class MeshKind { Basis, Wrapped, Imported, ZGrid };
  struct MeshEntry {
    MeshKind kind = MeshKind::Imported;
    int uid = 0;
    QString name, path;
    TriMesh mesh;
    glm::dmat4 toWorld{1.0};
    int viewId = 0;
    QColor color;
    bool visible = true, wireframe = false, highlightFixed = false, showIntersections = false;
    double opacity = 1.0, specular = 0.2;  // display options (C.1: colour and specular highlighting)
    int distanceTo = 0;  // uid of the reference mesh, 0 = none
    QTreeWidgetItem* item = nullptr;
  };

  void buildMenus();
  void buildDocks();
  void restoreSettings();
  void saveSettings();
  void reportError(const QString& what);
  void addVolume(Volume volume, const QString& path, const QString& name);
  void clearAll();
  void setTarget(int index);
  MeshEntry* addMeshEntry(MeshKind kind, TriMesh mesh, const glm::dmat4& toWorld, const QString& name,
                          const QString& path, QColor color);
  void removeMeshEntry(int uid);
  MeshEntry* meshByKind(MeshKind kind) const;
  MeshEntry* meshByUid(int uid) const;
  MeshEntry* selectedMesh() const;
  VolumeEntry* selectedVolume() const;
  void refreshMeshColours(MeshEntry& m);
  void refreshDistanceTargets();
  void onSelectionChanged();
  void onItemChanged(QTreeWidgetItem* item, int column);
  void onStepChanged(int step);
  void onRunThreadFinished();
  void showVolumeOptions(VolumeEntry& v);
  void applyVolumeDisplay(VolumeEntry& v);
  void resetSession();
  void markDirty() { dirty_ = autosaveDirty_ = true; updateTitle(); }
  void setupAutosave();
  void removeAutosave();
  void updateTitle();
  /// Puts `path` first in File > Open Recent; a volume's reading options are remembered
  /// with it ("files/recentOptions": "KEY VALUE ..." words of readOptionWords, a tab, the path).
  void addRecent(const QString& path, const VolumeReadOptions& options = {});
  void rebuildRecentMenu();
  /// The options remembered for `path` (defaults if none, or if they no longer parse).
  VolumeReadOptions recentReadOptions(const QString& path);
  void openAny(const QString& path, const VolumeReadOptions& options = {});
  /// For a .vdb holding several float grids whose grid is not chosen yet: asks which one
  /// and sets options.vdbGridName. False if the user cancelled. Throws the listing's errors.
  bool chooseVdbGrid(const QString& path, VolumeReadOptions& options);
  /// The grid index the user picks among `labels` with `question` (-1: cancelled);
  /// `fallback` when not interactive and no chooser is set.
  int askVdbGrid(const QStringList& labels, const QString& question, int fallback);
  /// After a failed read: was it a remembered grid or series (Open Recent, a project's
  /// volopt) that the file or folder no longer holds? If so, says so and asks again with the
  /// current list; Chosen puts the answer in `options`, `notice` gets what has gone.
  enum class Reask { NotGone, Chosen, Cancelled };
  Reask reaskIfGone(const QString& path, VolumeReadOptions& options, QString& notice);
  bool maybeSave();
  ProjectFile currentProject() const;
  // Display options in projects (ProjectFile::volumeDisplay, meshDisplay, ...).
  VolumeDisplay volumeDisplayOf(const VolumeEntry& v) const;
  MeshDisplay meshDisplayOf(const MeshEntry& m) const;
  /// The project's name of a mesh: "basis", "wrapped", "mesh:N" or "zgrid:N" (N = its
  /// place among the imported meshes / Z-grids, the order of meshPaths / zgridPaths).
  std::string projectItemOf(const MeshEntry& m) const;
  void restoreVolumeDisplay(VolumeEntry& v, const VolumeDisplay& d);
  /// Applies `d` to mesh `m` (the project's `item`); its distance-to waits in restored_
  /// until the mesh it names exists (the wrapped mesh only after the re-run).
  void restoreMeshDisplay(MeshEntry& m, const MeshDisplay& d, const std::string& item);
  void resolveRestoredDistances();
  QString dialogFolder() const;

  bool interactive_ = true;
  bool dirty_ = false;
  bool reasked_ = false;  // openProject: a gone grid/series was chosen again (unsaved change)
  bool autosaveDirty_ = false;  // changed since the last autosave
  QString autosavePath_;
  QTimer* autosaveTimer_ = nullptr;
  QString lastError_;
  QString projectPath_;

  SceneView* view_ = nullptr;
  ProcessPanel* panel_ = nullptr;
  QTreeWidget* dataList_ = nullptr;
  QTreeWidgetItem* volumesRoot_ = nullptr;
  QTreeWidgetItem* paintRoot_ = nullptr;
  QTreeWidgetItem* meshesRoot_ = nullptr;
  QTreeWidgetItem* zgridsRoot_ = nullptr;
  QStackedWidget* optionsStack_ = nullptr;
  // volume options
  QComboBox* cmapCombo_ = nullptr;
  QDoubleSpinBox* clipLo_ = nullptr;
  QDoubleSpinBox* clipHi_ = nullptr;
  std::array<QSlider*, 3> sliceSliders_{};
  std::array<QLabel*, 3> sliceLabels_{};
  std::array<QCheckBox*, 3> sliceChecks_{};
  // mesh options
  QPushButton* colorButton_ = nullptr;
  QCheckBox* wireframeCheck_ = nullptr;
  std::function<int(const QStringList&)> seriesChooser_;
  std::function<int(const QStringList&)> gridChooser_;
  /// Reads with `options`; a DICOM folder whose series is not (or no longer) known asks
  /// which one and records the choice in `options`.
  Volume readVolumeAsking(const std::string& path, VolumeReadOptions& options);
  QDoubleSpinBox* opacitySpin_ = nullptr;
  QDoubleSpinBox* specularSpin_ = nullptr;
  QCheckBox* fixedCheck_ = nullptr;
  QCheckBox* intersectCheck_ = nullptr;
  QComboBox* distanceCombo_ = nullptr;
  QLabel* meshInfo_ = nullptr;
  QMenu* recentMenu_ = nullptr;
  // permanent status bar fields: the target volume, the last autosave
  QLabel* volumeStatus_ = nullptr;
  QLabel* autosaveStatus_ = nullptr;

  std::vector<std::unique_ptr<VolumeEntry>> volumes_;
  int target_ = -1;
  std::vector<std::unique_ptr<MeshEntry>> meshes_;
  int nextUid_ = 1;
  int basisCellSize_ = 0;
  std::vector<std::array<std::int32_t, 3>> paintedCells_;

  // The session references sessionVolume_, which must outlive it (declared first).
  Volume sessionVolume_;
  std::unique_ptr<WrapSession> session_;
  std::vector<std::int64_t> tightenFrom_;
  QThread* runThread_ = nullptr;
  std::shared_ptr<RunJob> job_;
  // Project restore: after the rerun, replay these and show `pendingStep_`.
  std::int64_t pendingStep_ = -1;
  std::vector<std::int64_t> pendingTighten_;
  // Project restore: display options of items created later (the wrapped mesh after the
  // re-run, distance-to references), and the mesh uids of the project's item names.
  struct RestoredDisplay {
    std::map<std::string, int> uids;                       // project item -> MeshEntry::uid
    std::vector<std::pair<int, std::string>> distanceTo;  // mesh uid -> project item
    MeshDisplay basis, wrapped;
    bool waitingForRun = false;
  };
  RestoredDisplay restored_;

  std::vector<glm::vec3> scratch_;
  QElapsedTimer scrubTimer_;
  double lastScrubMs_ = -1.0;
};

}  // namespace surfwrap::gui
