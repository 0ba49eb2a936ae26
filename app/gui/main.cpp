// surfwrap-gui [VOLUME|PROJECT.swproj] [--demo NAME] [--screenshot FILE] [--size WxH] [--run] [--step N] ...
// Without arguments the built-in demo (a synthetic seismic salt dome) opens, so the
// README's run command shows the product working. The batch flags (--screenshot,
// --save-project, --paint-stroke, --recover, --autosave-seconds) let tests and scripts drive
// the real application, e.g. kill it mid-painting and check that the next start restores
// the paint (tests/gui/crash_recovery_test.cpp).
#include <cstdio>

#include <clocale>

#include <QApplication>
#include <QCommandLineParser>
#include <QSignalSpy>
#include <QTimer>

#include <algorithm>
#include <optional>
#include <vector>

#include "main_window.h"
#include "painter/mesh_painter_window.h"
#include "process_panel.h"
#include "surfwrap/painter/painter_model.h"

using surfwrap::gui::MainWindow;

namespace {
int fail(const QString& msg) {
  std::fprintf(stderr, "surfwrap-gui: %s\n", msg.toLocal8Bit().constData());
  return 2;
}

// One --paint-stroke: ORIENTATION,LO,HI,U0,V0,U1,V1,RADIUS.
struct Stroke {
  surfwrap::painter::Orientation orientation = surfwrap::painter::Orientation::Time;
  int lo = 0, hi = 0;
  double u0 = 0, v0 = 0, u1 = 0, v1 = 0, radius = 1;
};

std::optional<Stroke> parseStroke(const QString& spec) {
  const QStringList f = spec.split(',');
  if (f.size() != 8) return std::nullopt;
  Stroke s;
  const QString o = f[0].trimmed().toLower();
  if (o == "inline") s.orientation = surfwrap::painter::Orientation::Inline;
  else if (o == "crossline") s.orientation = surfwrap::painter::Orientation::Crossline;
  else if (o == "time") s.orientation = surfwrap::painter::Orientation::Time;
  else return std::nullopt;
  bool ok[7];
  s.lo = f[1].toInt(&ok[0]);
  s.hi = f[2].toInt(&ok[1]);
  s.u0 = f[3].toDouble(&ok[2]);
  s.v0 = f[4].toDouble(&ok[3]);
  s.u1 = f[5].toDouble(&ok[4]);
  s.v1 = f[6].toDouble(&ok[5]);
  s.radius = f[7].toDouble(&ok[6]);
  for (bool b : ok)
    if (!b) return std::nullopt;
  if (s.lo < 0 || s.hi < s.lo || !(s.radius > 0 && s.radius <= 1000)) return std::nullopt;
  return s;
}
}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  // QCoreApplication sets the C library's locale from the environment (setlocale(LC_ALL, "")).
  // Every number the libraries write or parse (projects, reports, Z-grids, headers) goes through
  // the C library, so in a decimal-comma locale a project would be written as "elasticity 0,5"
  // and refused on reopening. Numbers stay in the C locale; the rest (text, collation) follows
  // the user's.
  std::setlocale(LC_NUMERIC, "C");
  QApplication::setOrganizationName("SurfaceWrapping");
  QApplication::setApplicationName("surfwrap-gui");
  QApplication::setApplicationVersion("0.1.0");

  QCommandLineParser cli;
  cli.setApplicationDescription("Surface Wrapping: semi-automatic 3D segmentation by deformable meshes.");
  cli.addHelpOption();
  cli.addVersionOption();
  cli.addPositionalArgument("input", "A volume (.nii .nii.gz .nrrd .mha .sgy .vdb, DICOM folder) or a .swproj project.");
  QCommandLineOption screenshot("screenshot", "Render the window after loading (and --run), write PNG FILE, exit.", "FILE");
  QCommandLineOption size("size", "Window size, e.g. 1600x1000.", "WxH");
  QCommandLineOption run("run", "Create a basis (volume box) if there is none and run the process.");
  QCommandLineOption step("step", "Show step N after --run (default: the last).", "N");
  QCommandLineOption demo("demo", "Open a built-in demo volume: salt-dome (default), mr-phantom, faulted-horizon.", "NAME");
  QCommandLineOption drape("drape", "Use Surface Draping instead of Surface Wrapping.");
  QCommandLineOption fixed("highlight-fixed", "Turn on Highlight Fixed Vertices for the result.");
  QCommandLineOption distance("distance-to-basis", "Colour the result by its distance to the basis mesh.");
  QCommandLineOption demoSize("demo-size", "Main dimension of the demo volume in voxels (default: its own).", "N");
  QCommandLineOption paintCell("paint-cell", "Cell size of the demo's stand-in paint (default 4).", "C");
  QCommandLineOption scrub("scrub-timing", "After --run, move the steps slider to K positions and log the time "
                                           "from each slider change to its rendered frame.", "K");
  QCommandLineOption slices("slices", "Slice indices I,J,K of the target volume; -1 hides a slice.", "I,J,K");
  QCommandLineOption boxBasis("box-basis", "With --run: start from the volume box (Basis from Volume Box) even "
                                           "when a basis exists.");
  QCommandLineOption autosaveSeconds("autosave-seconds",
                                     "Seconds between autosaves of changed work (default 120).", "N");
  QCommandLineOption paintStroke(
      "paint-stroke",
      "Open the Mesh Painter and paint one brush stroke, as a mouse drag does: ORIENTATION,LO,HI,U0,V0,U1,V1,R "
      "(inline|crossline|time; slab LO..HI in slice indices; from (U0,V0) to (U1,V1) on slice LO, brush radius R "
      "voxels). Repeatable. --paint-cell sets the painter's resolution when nothing is painted yet.",
      "SPEC");
  QCommandLineOption recover("recover", "Restore the autosaved work of a session that did not close normally "
                                        "without asking, and print what was restored.");
  QCommandLineOption saveProjectOpt("save-project", "After loading (and --recover, --run), save the project to "
                                                    "FILE and exit (after --screenshot, if given).", "FILE");
  cli.addOptions({screenshot, size, run, step, demo, drape, fixed, slices, distance, demoSize, paintCell, scrub, boxBasis,
                  autosaveSeconds, paintStroke, recover, saveProjectOpt});
  cli.process(app);

  std::vector<Stroke> strokes;
  for (const QString& spec : cli.values(paintStroke)) {
    const auto st = parseStroke(spec);
    if (!st) return fail("--paint-stroke expects inline|crossline|time,LO,HI,U0,V0,U1,V1,R with 0 <= LO <= HI and "
                         "0 < R <= 1000, got '" + spec + "'");
    strokes.push_back(*st);
  }

  MainWindow w;
  // Batch runs write their outputs and exit; they never show dialogs.
  const bool batch = cli.isSet(screenshot) || cli.isSet(saveProjectOpt);
  if (cli.isSet(autosaveSeconds)) {
    bool ok = false;
    const int sec = cli.value(autosaveSeconds).toInt(&ok);
    if (!ok || sec < 1 || sec > 86400)
      return fail("--autosave-seconds expects 1..86400, got '" + cli.value(autosaveSeconds) + "'");
    w.setAutosaveInterval(sec);
  }
  w.setInteractive(!batch);
  if (cli.isSet(size)) {
    const QStringList wh = cli.value(size).split('x');
    bool okW = false, okH = false;
    const int width = wh.size() == 2 ? wh[0].toInt(&okW) : 0, height = wh.size() == 2 ? wh[1].toInt(&okH) : 0;
    if (!okW || !okH || width < 200 || height < 200 || width > 10000 || height > 10000)
      return fail("--size expects WxH between 200x200 and 10000x10000, got '" + cli.value(size) + "'");
    w.resize(width, height);
  }
  int wantStep = -1;
  if (cli.isSet(step)) {
    bool ok = false;
    wantStep = cli.value(step).toInt(&ok);
    if (!ok || wantStep < 0) return fail("--step expects a non-negative integer, got '" + cli.value(step) + "'");
  }
  w.show();

  const QStringList inputs = cli.positionalArguments();
  bool loaded = false;
  if (!inputs.isEmpty()) {
    const QString in = inputs.first();
    loaded = in.endsWith(".swproj", Qt::CaseInsensitive) ? w.openProject(in) : w.openVolume(in);
    if (!loaded && batch) return fail(w.lastError());
  } else {
    loaded = w.loadDemo(cli.isSet(demo) ? cli.value(demo) : QString("salt-dome"), cli.value(demoSize).toInt(),
                        cli.isSet(paintCell) ? cli.value(paintCell).toInt() : 4);
    if (!loaded && batch) return fail(w.lastError());
  }
  if (cli.isSet(recover)) {
    // The answer "Yes" to the restore question, without the dialog.
    if (!w.hasRecoverableWork()) {
      if (batch) {
        fail("no autosaved work to recover (" + w.autosavePath() + ")");
        return 5;
      }
    } else if (!w.restoreAutosave()) {
      if (batch) return fail(w.lastError());
    } else {
      std::printf("recovered %s: %zu painted cells (cell size %d)%s\n", w.autosavePath().toLocal8Bit().constData(),
                  w.paintedCellCount(), w.basisCellSize(), w.basisMeshViewId() != 0 ? ", basis rebuilt" : "");
      std::fflush(stdout);
    }
  } else if (!batch) {
    QTimer::singleShot(0, &w, [&w] { w.offerRecovery(); });
  }
  // Batch runs neither autosave nor offer recovery (--recover aside): they are not the user's
  // work, and a batch --recover leaves the autosave for the next interactive start.
  if (batch) w.setAutosavePath(QString());

  if (!strokes.empty()) {
    MeshPainterWindow* painterWindow = w.openPainter();
    if (!painterWindow) return fail(w.lastError());
    surfwrap::painter::PainterModel& m = painterWindow->model();
    try {
      if (cli.isSet(paintCell) && m.paintedCellCount() == 0) m.setCellSize(std::max(1, cli.value(paintCell).toInt()));
      for (const Stroke& st : strokes) {
        if (st.hi >= m.sliceCount(st.orientation))
          return fail(QString("--paint-stroke: slab %1..%2 outside 0..%3").arg(st.lo).arg(st.hi)
                          .arg(m.sliceCount(st.orientation) - 1));
        m.setOrientation(st.orientation);
        m.setCurrentSlice(st.orientation, st.lo);
        m.setRange(st.orientation, st.lo, st.hi);
        m.beginStroke(surfwrap::painter::Tool::Brush);
        m.dab(st.orientation, st.u0, st.v0, st.radius);
        m.dab(st.orientation, st.u1, st.v1, st.radius);
        m.endStroke();
      }
    } catch (const surfwrap::Error& e) {
      return fail(QString("--paint-stroke: ") + e.what());
    }
    std::printf("painted %lld cells (cell size %d) in the Mesh Painter\n", static_cast<long long>(m.paintedCellCount()),
                m.cellSize());
    std::fflush(stdout);
  }
  if (cli.isSet(drape)) w.processPanel()->setMode(surfwrap::gui::ProcessMode::Draping);
  if (cli.isSet(slices)) {
    const QStringList ijk = cli.value(slices).split(',');
    bool ok[3] = {false, false, false};
    if (ijk.size() != 3) return fail("--slices expects I,J,K");
    const int si = ijk[0].toInt(&ok[0]), sj = ijk[1].toInt(&ok[1]), sk = ijk[2].toInt(&ok[2]);
    if (!ok[0] || !ok[1] || !ok[2]) return fail("--slices expects three integers I,J,K");
    w.setSlicePositions(si, sj, sk);
  }

  auto finish = [&] {
    if (!batch) return;
    // Let layouts settle and the 3D view render once before composing the picture.
    QTimer::singleShot(300, &w, [&] {
      QApplication::processEvents();
      if (cli.isSet(screenshot)) {
        const QImage img = w.composeScreenshot();
        if (!img.save(cli.value(screenshot))) {
          fail("cannot write " + cli.value(screenshot));
          QApplication::exit(3);
          return;
        }
        std::printf("wrote %s (%dx%d)\n", cli.value(screenshot).toLocal8Bit().constData(), img.width(), img.height());
      }
      if (cli.isSet(saveProjectOpt)) {
        if (!w.saveProjectTo(cli.value(saveProjectOpt))) {
          QApplication::exit(3);
          return;
        }
        std::printf("saved %s\n", cli.value(saveProjectOpt).toLocal8Bit().constData());
      }
      QApplication::exit(0);
    });
  };

  if (cli.isSet(run) && loaded) {
    QObject::connect(&w, &MainWindow::runFinished, &w, [&](bool ok) {
      if (!ok && batch) {
        fail(w.lastError());
        QApplication::exit(4);
        return;
      }
      if (cli.isSet(scrub)) {
        // Slider positions spread over the cached steps; each waits for its frame.
        const int k = std::max(2, cli.value(scrub).toInt());
        const int last = w.processPanel()->stepCount() - 1;
        std::vector<double> ms;
        for (int i = 0; i < k; ++i) {
          const int target = (i % 2 == 0) ? last * i / (2 * k) : last - last * i / (2 * k);
          QSignalSpy frame(w.sceneView(), &surfwrap::gui::SceneView::frameRendered);
          w.processPanel()->setCurrentStep(target);
          if (frame.count() > 0 || frame.wait(30000)) ms.push_back(w.lastScrubMs());
        }
        std::sort(ms.begin(), ms.end());
        if (!ms.empty())
          std::printf("scrub timing: %zu slider changes, median %.1f ms, min %.1f ms, max %.1f ms\n", ms.size(),
                      ms[ms.size() / 2], ms.front(), ms.back());
      }
      if (wantStep >= 0) w.processPanel()->setCurrentStep(wantStep);
      if (cli.isSet(fixed)) w.setHighlightFixed(true);
      if (cli.isSet(distance)) w.setDistanceToBasis(true);
      finish();
    });
    QTimer::singleShot(0, &w, [&] {
      if (w.isRunning()) return;  // a recovered project is re-running already; runFinished follows
      if ((w.basisMeshViewId() == 0 || cli.isSet(boxBasis)) && !w.basisFromBox()) {
        if (batch) QApplication::exit(fail(w.lastError()));
        return;
      }
      if (!w.startRun() && batch) QApplication::exit(fail(w.lastError()));
    });
  } else if (w.isRunning()) {
    // A recovered (or opened) project re-runs to show its saved step: finish after that.
    QObject::connect(&w, &MainWindow::runFinished, &w, [&](bool) { finish(); }, Qt::SingleShotConnection);
  } else {
    finish();
  }
  return app.exec();
}
