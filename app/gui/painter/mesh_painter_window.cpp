#include "painter/mesh_painter_window.h"

#include <QAction>
#include <QActionGroup>
#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QColorDialog>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QDoubleValidator>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QMessageBox>
#include <QPainter>
#include <QPushButton>
#include <QScrollArea>
#include <QStatusBar>
#include <QToolBar>
#include <QToolButton>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>

#include "painter/histogram_palette.h"
#include "painter/range_slider.h"
#include "painter/slab_binding.h"
#include "painter/slice_view.h"
#include "surfwrap/core/histogram.h"
#include "surfwrap/painter/painter_model.h"

using surfwrap::painter::Orientation;
using surfwrap::painter::PainterModel;

namespace {

const double kBrushMenu[] = {0.5, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64};

// A small icon drawn with QPainter (no image files to ship), sized for high-DPI.
QIcon toolIcon(const QString& kind, const QColor& accent) {
  QPixmap pm(48, 48);
  pm.fill(Qt::transparent);
  QPainter p(&pm);
  p.setRenderHint(QPainter::Antialiasing);
  p.setPen(QPen(Qt::black, 2.5));
  if (kind == "brush") {
    p.setBrush(accent);
    p.drawEllipse(QRectF(8, 8, 32, 32));
  } else if (kind == "eraser") {
    p.setBrush(Qt::white);
    p.drawEllipse(QRectF(8, 8, 32, 32));
    p.drawLine(QPointF(14, 14), QPointF(34, 34));
    p.drawLine(QPointF(14, 34), QPointF(34, 14));
  } else if (kind == "fill") {
    QPolygonF b;
    b << QPointF(10, 22) << QPointF(26, 8) << QPointF(42, 24) << QPointF(26, 40);
    p.setBrush(QColor(235, 235, 235));
    p.drawPolygon(b);
    p.setBrush(accent);
    p.drawEllipse(QRectF(4, 28, 10, 16));
  } else if (kind == "color") {
    p.setBrush(accent);
    p.drawRoundedRect(QRectF(6, 10, 36, 28), 4, 4);
  }
  return QIcon(pm);
}

QString number(double v) { return QString::number(v, 'g', 10); }

}  // namespace

MeshPainterWindow::MeshPainterWindow(const surfwrap::Volume& target, const surfwrap::Classifier& classifier,
                                     QWidget* parent)
    : QMainWindow(parent), target_(target) {
  setWindowTitle(tr("Mesh Painter"));
  setAttribute(Qt::WA_DeleteOnClose, false);
  model_ = std::make_unique<PainterModel>(target_, 1);
  // Start where the thesis' channel workflow starts: a time/depth slice for seismic, the
  // middle slice otherwise, with the whole volume as the slab.
  model_->setClassifier(classifier);
  model_->setOrientation(Orientation::Time);
  model_->setCurrentSlice(model_->sliceCount(Orientation::Time) / 2);
  displayVolumes_.push_back(target_);

  confirm_ = [this](const QString& text) {
    return QMessageBox::warning(this, tr("Mesh Painter"), text, QMessageBox::Ok | QMessageBox::Cancel,
                                QMessageBox::Cancel) == QMessageBox::Ok;
  };

  view_ = new SliceView(*model_, this);
  slider_ = new RangeSlider(this);
  painter_gui::bindRangeSlider(*slider_, *model_);

  auto* right = new QWidget(this);
  auto* rl = new QVBoxLayout(right);
  rl->setContentsMargins(0, 0, 0, 0);
  rl->addWidget(view_, 1);
  rl->addWidget(slider_);

  panel_ = new QScrollArea(this);
  panel_->setWidget(buildControlPanel());
  panel_->setWidgetResizable(true);
  panel_->setMinimumWidth(panel_->widget()->sizeHint().width() + 20);
  panel_->setObjectName("controlPanel");

  auto* central = new QWidget(this);
  auto* cl = new QHBoxLayout(central);
  cl->setContentsMargins(4, 4, 4, 4);
  cl->addWidget(panel_);
  cl->addWidget(right, 1);
  setCentralWidget(central);

  buildToolbar();
  statusBar();

  // Model -> view: the single place where model changes reach the widgets.
  listenerId_ = model_->addListener([this](const surfwrap::painter::Change& c) { onModelChanged(c.flags); });

  connect(slider_, &RangeSlider::currentChanged, this, [this](int s) { model_->setCurrentSlice(s); });
  connect(view_, &SliceView::sliceStepRequested, this,
          [this](int dir) { model_->setCurrentSlice(model_->currentSlice() + dir); });
  connect(view_, &SliceView::maximizeToggled, this, [this](bool on) { panel_->setVisible(!on); });
  connect(view_, &SliceView::message, this, &MeshPainterWindow::say);
  connect(view_, &SliceView::toolChanged, this, [this](PainterTool t) {
    brushAction_->setChecked(t == PainterTool::Brush);
    eraserAction_->setChecked(t == PainterTool::Eraser);
    fillAction_->setChecked(t == PainterTool::FloodFill);
  });
  connect(view_, &SliceView::brushRadiusChanged, this, [this](double) { refreshBrushMenu(); });

  resize(1100, 760);
  showTargetText();
  onModelChanged(~0u);
}

MeshPainterWindow::~MeshPainterWindow() {
  if (model_) model_->removeListener(listenerId_);
  // The slice view and the slider refer to the model: delete them while it still exists
  // (child widgets would otherwise die after model_, and may still get focus events).
  delete takeCentralWidget();
  delete targetHistWindow_;
  delete displayHistWindow_;
}

QWidget* MeshPainterWindow::controlPanel() const { return panel_; }

// ---- toolbar (C.3.2) ------------------------------------------------------------------

void MeshPainterWindow::buildToolbar() {
  QToolBar* tb = addToolBar(tr("Tools"));
  tb->setObjectName("painterToolbar");
  tb->setMovable(false);
  tb->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
  auto* group = new QActionGroup(this);
  brushAction_ = tb->addAction(toolIcon("brush", QColor(0, 200, 255)), tr("Brush"));
  brushAction_->setShortcut(QKeySequence(Qt::Key_B));
  brushAction_->setToolTip(tr("Brush (B). Hold Shift to erase."));
  eraserAction_ = tb->addAction(toolIcon("eraser", Qt::white), tr("Eraser"));
  eraserAction_->setShortcut(QKeySequence(Qt::Key_E));
  eraserAction_->setToolTip(tr("Eraser (E). Hold Shift to paint."));
  fillAction_ = tb->addAction(toolIcon("fill", QColor(0, 200, 255)), tr("Flood Fill"));
  fillAction_->setShortcut(QKeySequence(Qt::Key_F));
  fillAction_->setToolTip(tr("Flood fill a closed painted region through the slab (F)"));
  for (QAction* a : {brushAction_, eraserAction_, fillAction_}) {
    a->setCheckable(true);
    group->addAction(a);
  }
  brushAction_->setChecked(true);
  connect(brushAction_, &QAction::triggered, this, [this] { view_->setTool(PainterTool::Brush); });
  connect(eraserAction_, &QAction::triggered, this, [this] { view_->setTool(PainterTool::Eraser); });
  connect(fillAction_, &QAction::triggered, this, [this] { view_->setTool(PainterTool::FloodFill); });
  tb->addSeparator();

  tb->addWidget(new QLabel(tr(" Brush Size "), tb));
  brushCombo_ = new QComboBox(tb);
  brushCombo_->setToolTip(tr("Brush / eraser radius in voxels ([ smaller, ] larger)"));
  for (double r : kBrushMenu) brushCombo_->addItem(number(r), r);
  tb->addWidget(brushCombo_);
  connect(brushCombo_, &QComboBox::activated, this,
          [this](int i) { view_->setBrushRadius(brushCombo_->itemData(i).toDouble()); });
  auto* smaller = new QAction(tr("Smaller Brush"), this);
  smaller->setShortcut(QKeySequence(Qt::Key_BracketLeft));
  connect(smaller, &QAction::triggered, this, [this] { view_->stepBrushSize(-1); });
  auto* larger = new QAction(tr("Larger Brush"), this);
  larger->setShortcut(QKeySequence(Qt::Key_BracketRight));
  connect(larger, &QAction::triggered, this, [this] { view_->stepBrushSize(+1); });
  addAction(smaller);
  addAction(larger);
  refreshBrushMenu();

  auto* hold = new QCheckBox(tr("Hold To Paint"), tb);
  hold->setChecked(view_->holdToPaint());
  hold->setToolTip(tr("On: paint while the button is held. Off: click to start painting, click again to stop."));
  hold->setFocusPolicy(Qt::NoFocus);
  tb->addWidget(hold);
  connect(hold, &QCheckBox::toggled, view_, &SliceView::setHoldToPaint);
  tb->addSeparator();

  tb->addWidget(new QLabel(tr(" Slice "), tb));
  orientationCombo_ = new QComboBox(tb);
  for (Orientation o : {Orientation::Inline, Orientation::Crossline, Orientation::Time})
    orientationCombo_->addItem(QString::fromUtf8(surfwrap::painter::orientationName(o)), int(o));
  orientationCombo_->setCurrentIndex(orientationCombo_->findData(int(model_->orientation())));
  orientationCombo_->setFocusPolicy(Qt::NoFocus);
  tb->addWidget(orientationCombo_);
  connect(orientationCombo_, &QComboBox::activated, this, [this](int i) {
    if (model_->inStroke()) model_->endStroke();
    model_->setOrientation(Orientation(orientationCombo_->itemData(i).toInt()));
    view_->fitToView();
  });
  tb->addSeparator();

  undoAction_ = tb->addAction(style()->standardIcon(QStyle::SP_ArrowBack), tr("Undo"));
  undoAction_->setShortcuts({QKeySequence(Qt::CTRL | Qt::Key_Z)});
  connect(undoAction_, &QAction::triggered, this, [this] {
    if (!model_->inStroke()) model_->undo();
  });
  redoAction_ = tb->addAction(style()->standardIcon(QStyle::SP_ArrowForward), tr("Redo"));
  redoAction_->setShortcuts({QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_Z), QKeySequence(Qt::CTRL | Qt::Key_Y)});
  connect(redoAction_, &QAction::triggered, this, [this] {
    if (!model_->inStroke()) model_->redo();
  });

  flashAction_ = new QAction(tr("Flash Paint"), this);
  flashAction_->setShortcut(QKeySequence(Qt::Key_T));
  flashAction_->setCheckable(true);
  addAction(flashAction_);
  connect(flashAction_, &QAction::toggled, this, [this](bool on) {
    view_->setFlashPaint(on);
    if (flashBox_->isChecked() != on) flashBox_->setChecked(on);
  });

  auto* spacer = new QWidget(tb);
  spacer->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Preferred);
  tb->addWidget(spacer);
  QAction* done = tb->addAction(style()->standardIcon(QStyle::SP_DialogApplyButton), tr("Done"));
  done->setToolTip(tr("Build the basis mesh from the paint and hand it to the process panel"));
  connect(done, &QAction::triggered, this, [this] { finish(); });
}

void MeshPainterWindow::refreshBrushMenu() {
  const double r = view_->brushRadius();
  int idx = brushCombo_->findData(r);
  if (idx < 0) {
    brushCombo_->addItem(number(r), r);
    idx = brushCombo_->count() - 1;
  }
  brushCombo_->setCurrentIndex(idx);
}

// ---- control panel (C.3.3) ------------------------------------------------------------

QWidget* MeshPainterWindow::buildControlPanel() {
  auto* panel = new QWidget;
  auto* vl = new QVBoxLayout(panel);

  // Mesh Modeling (C.3.3.1)
  auto* mm = new QGroupBox(tr("Mesh Modeling"), panel);
  auto* mf = new QFormLayout(mm);
  auto makeEdit = [mm] {
    auto* e = new QLineEdit(mm);
    e->setValidator(new QDoubleValidator(e));
    e->setMaximumWidth(90);
    return e;
  };
  lo1_ = makeEdit();
  hi1_ = makeEdit();
  auto* r1 = new QHBoxLayout;
  r1->addWidget(lo1_);
  r1->addWidget(new QLabel(tr("to"), mm));
  r1->addWidget(hi1_);
  mf->addRow(tr("Target Values"), r1);
  second_ = new QCheckBox(tr("Second range"), mm);
  lo2_ = makeEdit();
  hi2_ = makeEdit();
  auto* r2 = new QHBoxLayout;
  r2->addWidget(lo2_);
  r2->addWidget(new QLabel(tr("to"), mm));
  r2->addWidget(hi2_);
  mf->addRow(second_, r2);
  for (QLineEdit* e : {lo1_, hi1_, lo2_, hi2_})
    connect(e, &QLineEdit::editingFinished, this, &MeshPainterWindow::applyTargetText);
  connect(second_, &QCheckBox::toggled, this, [this](bool on) {
    lo2_->setEnabled(on);
    hi2_->setEnabled(on);
    applyTargetText();
  });
  auto* showTargetHist = new QPushButton(tr("Show Histogram"), mm);
  mf->addRow(showTargetHist);
  resolutionLabel_ = new QLabel(mm);
  mf->addRow(tr("Mesh resolution"), resolutionLabel_);
  auto* changeRes = new QPushButton(tr("Change Resolution..."), mm);
  mf->addRow(changeRes);
  connect(changeRes, &QPushButton::clicked, this, &MeshPainterWindow::openResolutionDialog);
  vl->addWidget(mm);

  // Target voxel range palette (C.3.1.1): floating, opened with the window.
  targetHistWindow_ = new QWidget(nullptr, Qt::Tool);
  targetHistWindow_->setWindowTitle(tr("Target Voxel Range"));
  targetHist_ = new HistogramPalette(targetHistWindow_);
  (new QVBoxLayout(targetHistWindow_))->addWidget(targetHist_);
  const surfwrap::Histogram targetHistogram = surfwrap::computeHistogram(target_, 256);
  targetHist_->setHistogram(targetHistogram);
  targetHist_->setBandColor(QColor(230, 30, 30));
  connect(targetHist_, &HistogramPalette::rangeChanged, this, [this](double lo, double hi) {
    lo1_->setText(number(lo));
    hi1_->setText(number(hi));
    applyTargetText();
  });
  connect(showTargetHist, &QPushButton::clicked, this, [this] {
    targetHistWindow_->show();
    targetHistWindow_->raise();
  });

  // Display Volume (C.3.3.2)
  auto* dv = new QGroupBox(tr("Display Volume"), panel);
  auto* df = new QFormLayout(dv);
  volumeCombo_ = new QComboBox(dv);
  volumeCombo_->addItem(tr("Target volume"));
  df->addRow(tr("Volume"), volumeCombo_);
  connect(volumeCombo_, &QComboBox::activated, this, [this](int i) {
    if (i < 0 || i >= int(displayVolumes_.size())) return;
    try {
      if (i == 0)
        model_->resetDisplayVolume();
      else
        model_->setDisplayVolume(displayVolumes_[std::size_t(i)]);
    } catch (const surfwrap::Error& e) {
      say(QString::fromUtf8(e.what()));
      return;
    }
    const auto h = surfwrap::computeHistogram(model_->displayVolume(), 256);
    displayHist_->setHistogram(h);
    displayHist_->setRange(h.lo, h.hi);
  });
  colormapCombo_ = new QComboBox(dv);
  colormapCombo_->addItems(painter_gui::colormapNames());
  df->addRow(tr("Colormap"), colormapCombo_);
  connect(colormapCombo_, &QComboBox::activated, this,
          [this](int i) { view_->setColormap(painter_gui::Colormap(i)); });
  auto* showDispHist = new QPushButton(tr("Show Histogram"), dv);
  df->addRow(showDispHist);
  auto* setScale = new QPushButton(tr("Set Scale..."), dv);
  df->addRow(setScale);
  connect(setScale, &QPushButton::clicked, this, &MeshPainterWindow::openScaleDialog);
  vl->addWidget(dv);

  displayHistWindow_ = new QWidget(nullptr, Qt::Tool);
  displayHistWindow_->setWindowTitle(tr("Display Volume Histogram"));
  displayHist_ = new HistogramPalette(displayHistWindow_);
  displayHist_->setBandColor(QColor(120, 120, 120));
  (new QVBoxLayout(displayHistWindow_))->addWidget(displayHist_);
  displayHist_->setHistogram(targetHistogram);
  displayHist_->setRange(targetHistogram.lo, targetHistogram.hi);
  connect(displayHist_, &HistogramPalette::rangeChanged, view_, &SliceView::setClipRange);
  connect(showDispHist, &QPushButton::clicked, this, [this] {
    displayHistWindow_->show();
    displayHistWindow_->raise();
  });

  // Appearance (C.3.3.3)
  auto* ap = new QGroupBox(tr("Appearance"), panel);
  auto* al = new QVBoxLayout(ap);
  auto colorButton = [ap, al](const QString& text, const QColor& c) {
    auto* b = new QToolButton(ap);
    b->setText(text);
    b->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
    b->setIcon(toolIcon("color", c));
    b->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
    al->addWidget(b);
    return b;
  };
  paintColorButton_ = colorButton(tr("Paint Color..."), view_->paintColor());
  targetColorButton_ = colorButton(tr("Target Voxel Color..."), view_->targetColor());
  target2ColorButton_ = colorButton(tr("Second Range Color..."), view_->secondTargetColor());
  connect(paintColorButton_, &QToolButton::clicked, this, [this] { chooseColor(0); });
  connect(targetColorButton_, &QToolButton::clicked, this, [this] { chooseColor(1); });
  connect(target2ColorButton_, &QToolButton::clicked, this, [this] { chooseColor(2); });
  onionBox_ = new QCheckBox(tr("Onion Skinning"), ap);
  onionBox_->setToolTip(tr("Overlay the target voxels of every slice in the brush range"));
  al->addWidget(onionBox_);
  connect(onionBox_, &QCheckBox::toggled, view_, &SliceView::setOnionSkin);
  flashBox_ = new QCheckBox(tr("Flash Paint (T)"), ap);
  al->addWidget(flashBox_);
  connect(flashBox_, &QCheckBox::toggled, this, [this](bool on) {
    if (flashAction_->isChecked() != on) flashAction_->setChecked(on);
  });
  vl->addWidget(ap);
  vl->addStretch(1);
  return panel;
}

void MeshPainterWindow::chooseColor(int which) {
  const QColor now = which == 0 ? view_->paintColor() : which == 1 ? view_->targetColor() : view_->secondTargetColor();
  const QColor c = QColorDialog::getColor(now, this, tr("Choose a colour"));
  if (!c.isValid()) return;
  if (which == 0) {
    view_->setPaintColor(c);
    paintColorButton_->setIcon(toolIcon("color", c));
  } else if (which == 1) {
    view_->setTargetColor(c);
    targetColorButton_->setIcon(toolIcon("color", c));
    targetHist_->setBandColor(c);
  } else {
    view_->setSecondTargetColor(c);
    target2ColorButton_->setIcon(toolIcon("color", c));
    showTargetText();
  }
}

void MeshPainterWindow::showTargetText() {
  const auto& cls = model_->classifier();
  if (!cls) return;
  lo1_->setText(number(cls->first().lo));
  hi1_->setText(number(cls->first().hi));
  const bool two = cls->second().has_value();
  second_->blockSignals(true);
  second_->setChecked(two);
  second_->blockSignals(false);
  lo2_->setEnabled(two);
  hi2_->setEnabled(two);
  if (two) {
    lo2_->setText(number(cls->second()->lo));
    hi2_->setText(number(cls->second()->hi));
  }
  targetHist_->blockSignals(true);
  targetHist_->setRange(cls->first().lo, cls->first().hi);
  targetHist_->blockSignals(false);
  targetHist_->setSecondRange(two, two ? cls->second()->lo : 0.0, two ? cls->second()->hi : 0.0,
                              view_->secondTargetColor());
}

void MeshPainterWindow::applyTargetText() {
  bool ok1 = false, ok2 = false;
  const double lo = lo1_->text().toDouble(&ok1), hi = hi1_->text().toDouble(&ok2);
  if (!ok1 || !ok2) return;
  std::optional<surfwrap::TargetRange> second;
  if (second_->isChecked()) {
    bool a = false, b = false;
    const double l2 = lo2_->text().toDouble(&a), h2 = hi2_->text().toDouble(&b);
    if (a && b) second = surfwrap::TargetRange{l2, h2};
  }
  try {
    model_->setClassifier(surfwrap::Classifier({lo, hi}, second));
  } catch (const surfwrap::Error& e) {
    say(QString::fromUtf8(e.what()));  // e.g. an inverted range: keep the previous one
    showTargetText();
    return;
  }
  targetHist_->blockSignals(true);
  targetHist_->setRange(lo, hi);
  targetHist_->blockSignals(false);
}

void MeshPainterWindow::updateResolutionLabel() {
  const int c = model_->cellSize();
  resolutionLabel_->setText(tr("%1 voxel(s) per vertex").arg(c));
}

void MeshPainterWindow::openResolutionDialog() {
  QDialog dlg(this);
  dlg.setWindowTitle(tr("Change Mesh Resolution"));
  auto* l = new QVBoxLayout(&dlg);
  l->addWidget(new QLabel(tr("Voxels per vertex (painting a new resolution erases the paint):"), &dlg));
  auto* list = new QListWidget(&dlg);
  const auto& d = model_->dims();
  const std::int64_t smallest = std::min({d.nx, d.ny, d.nz});
  for (int c : {1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32}) {
    if (c > smallest) break;
    auto* item = new QListWidgetItem(QString::number(c), list);
    item->setData(Qt::UserRole, c);
    if (c == model_->cellSize()) list->setCurrentItem(item);
  }
  l->addWidget(list);
  auto* bb = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
  connect(bb, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
  connect(bb, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
  connect(list, &QListWidget::itemDoubleClicked, &dlg, &QDialog::accept);
  l->addWidget(bb);
  if (dlg.exec() != QDialog::Accepted || !list->currentItem()) return;
  changeResolution(list->currentItem()->data(Qt::UserRole).toInt());
}

bool MeshPainterWindow::changeResolution(int cellSize) {
  if (cellSize == model_->cellSize()) return true;
  const std::int64_t painted = model_->paintedCellCount();
  if (painted > 0 &&
      !confirm_(tr("Changing the mesh resolution erases the painted region (%1 cells) and the undo history. "
                   "Continue?")
                    .arg(painted)))
    return false;
  try {
    if (model_->inStroke()) model_->endStroke();
    model_->setCellSize(cellSize);
  } catch (const surfwrap::Error& e) {
    say(QString::fromUtf8(e.what()));
    return false;
  }
  say(tr("Mesh resolution set to %1 voxel(s) per vertex").arg(cellSize));
  return true;
}

void MeshPainterWindow::openScaleDialog() {
  QDialog dlg(this);
  dlg.setWindowTitle(tr("Mesh Painter Scale"));
  auto* f = new QFormLayout(&dlg);
  QDoubleSpinBox* boxes[3];
  const auto s = view_->axisScale();
  for (int a = 0; a < 3; ++a) {
    boxes[a] = new QDoubleSpinBox(&dlg);
    boxes[a]->setRange(0.01, 100.0);
    boxes[a]->setDecimals(3);
    boxes[a]->setSingleStep(0.1);
    boxes[a]->setValue(s[std::size_t(a)]);
    f->addRow(QString::fromStdString(target_.axes()[std::size_t(a)].name) + tr(" scale"), boxes[a]);
  }
  auto* bb = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
  connect(bb, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
  connect(bb, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
  f->addRow(bb);
  if (dlg.exec() != QDialog::Accepted) return;
  view_->setAxisScale({boxes[0]->value(), boxes[1]->value(), boxes[2]->value()});
}

void MeshPainterWindow::setColormap(int index) {
  if (index < 0 || index >= colormapCombo_->count()) return;
  colormapCombo_->setCurrentIndex(index);
  view_->setColormap(painter_gui::Colormap(index));
}

bool MeshPainterWindow::addDisplayVolume(const QString& name, const surfwrap::Volume& volume) {
  if (volume.empty() || !(volume.dims() == target_.dims())) {
    say(tr("%1 cannot be the display volume: it must have the target's dimensions (%2 x %3 x %4)")
            .arg(name)
            .arg(target_.nx())
            .arg(target_.ny())
            .arg(target_.nz()));
    return false;
  }
  displayVolumes_.push_back(volume);
  volumeCombo_->addItem(name);
  return true;
}

// ---- model -> widgets -----------------------------------------------------------------

void MeshPainterWindow::onModelChanged(std::uint32_t flags) {
  using namespace surfwrap::painter;
  view_->modelChanged(flags);
  if (flags & (ChangeRange | ChangeSlice | ChangeCellSize)) painter_gui::syncRangeSlider(*slider_, *model_);
  if (flags & ChangeSlice) {
    const int idx = orientationCombo_ ? orientationCombo_->findData(int(model_->orientation())) : -1;
    if (idx >= 0 && orientationCombo_->currentIndex() != idx) orientationCombo_->setCurrentIndex(idx);
  }
  if (flags & ChangeCellSize) updateResolutionLabel();
  if (flags & ChangeClassifier) showTargetText();
  if (undoAction_) {
    undoAction_->setEnabled(model_->canUndo());
    redoAction_->setEnabled(model_->canRedo());
  }
}

void MeshPainterWindow::say(const QString& text) {
  lastMessage_ = text;
  statusBar()->showMessage(text, 8000);
}

bool MeshPainterWindow::finish() {
  if (model_->inStroke()) model_->endStroke();
  if (model_->paintedCellCount() == 0) {
    // Nothing is lost and nothing is emitted; say what to do instead.
    say(tr("Nothing is painted: paint the region to wrap (Brush, B) before pressing Done."));
    auto* box = new QMessageBox(QMessageBox::Information, tr("Mesh Painter"), lastMessage_, QMessageBox::Ok, this);
    box->setAttribute(Qt::WA_DeleteOnClose);
    box->open();  // not modal-blocking: the user goes back to painting
    return false;
  }
  surfwrap::TriMesh mesh;
  surfwrap::painter::BasisMeshReport report;
  try {
    QApplication::setOverrideCursor(Qt::WaitCursor);
    mesh = model_->buildBasisMesh(&report);
    QApplication::restoreOverrideCursor();
  } catch (const surfwrap::Error& e) {
    QApplication::restoreOverrideCursor();
    say(QString::fromUtf8(e.what()));
    return false;
  }
  say(tr("Basis mesh: %1 vertices, %2 triangles from %3 cells")
          .arg(mesh.vertexCount())
          .arg(mesh.triangleCount())
          .arg(report.paintedCells));
  emit basisMeshReady(mesh, model_->cellSize());
  close();  // the process panel takes over; the paint stays in the model while the window lives
  return true;
}

void MeshPainterWindow::showEvent(QShowEvent* e) {
  QMainWindow::showEvent(e);
  if (!shownOnce_) {
    shownOnce_ = true;
    // C.3.1.1: the target range palette opens with the window, beside it.
    targetHistWindow_->resize(360, 170);
    targetHistWindow_->move(geometry().right() + 8, geometry().top());
    targetHistWindow_->show();
    view_->fitToView();
    view_->setFocus();
  }
}

void MeshPainterWindow::closeEvent(QCloseEvent* e) {
  if (model_->inStroke()) model_->endStroke();
  targetHistWindow_->hide();
  displayHistWindow_->hide();
  QMainWindow::closeEvent(e);
}
