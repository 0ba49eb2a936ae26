// surfwrap-gui [VOLUME|PROJECT.swproj] [--demo NAME] [--screenshot FILE] [--size WxH] [--run] [--step N]
// Without arguments the built-in demo (a synthetic seismic salt dome) opens, so the
// README's run command shows the product working.
#include <cstdio>

#include <QApplication>
#include <QCommandLineParser>
#include <QSignalSpy>
#include <QTimer>

#include <algorithm>
#include <vector>

#include "main_window.h"
#include "process_panel.h"

using surfwrap::gui::MainWindow;

namespace {
int fail(const QString& msg) {
  std::fprintf(stderr, "surfwrap-gui: %s\n", msg.toLocal8Bit().constData());
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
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
  cli.addOptions({screenshot, size, run, step, demo, drape, fixed, slices, distance, demoSize, paintCell, scrub, boxBasis});
  cli.process(app);

  MainWindow w;
  const bool batch = cli.isSet(screenshot);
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
  // Batch runs (screenshots) neither autosave nor offer recovery: they are not the user's work.
  if (batch) w.setAutosavePath(QString());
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
  if (!batch) QTimer::singleShot(0, &w, [&w] { w.offerRecovery(); });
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
      const QImage img = w.composeScreenshot();
      if (!img.save(cli.value(screenshot))) {
        fail("cannot write " + cli.value(screenshot));
        QApplication::exit(3);
        return;
      }
      std::printf("wrote %s (%dx%d)\n", cli.value(screenshot).toLocal8Bit().constData(), img.width(), img.height());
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
      if ((w.basisMeshViewId() == 0 || cli.isSet(boxBasis)) && !w.basisFromBox()) {
        if (batch) QApplication::exit(fail(w.lastError()));
        return;
      }
      if (!w.startRun() && batch) QApplication::exit(fail(w.lastError()));
    });
  } else {
    finish();
  }
  return app.exec();
}
