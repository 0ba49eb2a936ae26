#include "process_panel.h"

#include <algorithm>
#include <cmath>

#include <QCheckBox>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QFrame>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalBlocker>
#include <QScrollArea>
#include <QScrollBar>
#include <QSlider>
#include <QSpinBox>
#include <QVBoxLayout>

#include "plots.h"

namespace surfwrap::gui {

namespace {
// QScrollArea's sizeHint leaves out an as-needed vertical scroll bar, so the panel's default
// width would need a horizontal bar as soon as the vertical one shows.
class PanelScrollArea : public QScrollArea {
public:
  QSize sizeHint() const override {
    QSize s = QScrollArea::sizeHint();
    if (widget()) s.setWidth(std::max(s.width(), widget()->sizeHint().width() + 2 * frameWidth()) +
                             verticalScrollBar()->sizeHint().width());
    return s;
  }
};
}  // namespace

namespace {
// Progress bar text while nothing is computed: what to do next, with the shortcut.
const char* const kNotRunText = "Not run yet: Run (Ctrl+R) pre-computes the steps";

QDoubleSpinBox* makeDouble(const char* name, double lo, double hi, double step, int decimals, const QString& tip) {
  auto* s = new QDoubleSpinBox;
  s->setObjectName(name);
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(decimals);
  s->setToolTip(tip);
  s->setKeyboardTracking(false);
  return s;
}

QComboBox* makeSnapCombo(const char* name, const QString& tip) {
  auto* c = new QComboBox;
  c->setObjectName(name);
  c->addItem("None", int(SnapMode::None));
  c->addItem("Peak", int(SnapMode::Peak));
  c->addItem("Trough", int(SnapMode::Trough));
  c->setToolTip(tip);
  return c;
}

}  // namespace

ProcessPanel::ProcessPanel(QWidget* parent) : QWidget(parent) {
  // Inputs and parameters scroll; Run, progress, the plot, the steps slider and Tighten stay
  // pinned at the bottom (thesis C.1: Run at the bottom of the Properties Inspector), so on a
  // small screen the slider never scrolls out of sight after Run.
  auto* outer = new QVBoxLayout(this);
  outer->setContentsMargins(0, 0, 0, 0);
  outer->setSpacing(0);
  auto* scroll = new PanelScrollArea;
  scroll->setObjectName("parameterScroll");
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  auto* content = new QWidget;
  auto* top = new QVBoxLayout(content);
  top->setContentsMargins(4, 4, 4, 4);
  top->setSpacing(3);

  processCombo_ = new QComboBox;
  processCombo_->setObjectName("process");
  processCombo_->addItem("Surface Wrapping");
  processCombo_->addItem("Surface Draping");
  processCombo_->setToolTip("Surface Wrapping shrinks (or expands) a closed bounding mesh onto the target "
                            "(C.3); Surface Draping lowers (or raises) an open surface onto a horizon (C.4). "
                            "Ctrl+1 / Ctrl+2.");
  top->addWidget(processCombo_);

  // --- inputs ---
  auto* inputBox = new QGroupBox("Inputs");
  auto* inputLayout = new QVBoxLayout(inputBox);
  paintButton_ = new QPushButton("Paint Initial Bounding Mesh...");
  paintButton_->setMinimumWidth(10);
  paintButton_->setObjectName("paintButton");
  paintButton_->setToolTip("Opens the Mesh Painter window, where an initial bounding mesh can be created (Ctrl+P).");
  boxButton_ = new QPushButton("Basis from Volume Box");
  boxButton_->setMinimumWidth(10);
  boxButton_->setObjectName("boxButton");
  boxButton_->setToolTip("Use a box just inside the volume bounds as the bounding mesh (no painting; Ctrl+B). "
                         "With Expand Mesh off it shrinks onto everything in range.");
  basisLabel_ = new QLabel("No bounding mesh");
  basisLabel_->setObjectName("basisLabel");
  basisLabel_->setWordWrap(true);
  auto* basisRow = new QHBoxLayout;
  basisRow->addWidget(paintButton_);
  basisRow->addWidget(boxButton_);
  inputLayout->addLayout(basisRow);
  inputLayout->setSpacing(2);
  inputLayout->addWidget(basisLabel_);
  top->addWidget(inputBox);

  // --- target voxel range(s), thesis 3.4 eq. 3.1 ---
  auto* rangeBox = new QGroupBox("Target Voxel Range");
  auto* rangeLayout = new QFormLayout(rangeBox);
  rangeLayout->setVerticalSpacing(2);
  const QString loTip = "Lowest voxel value counted as target (inclusive).";
  const QString hiTip = "Highest voxel value counted as target (inclusive).";
  range1Lo_ = makeDouble("range1Lo", -1e9, 1e9, 1.0, 3, loTip);
  range1Hi_ = makeDouble("range1Hi", -1e9, 1e9, 1.0, 3, hiTip);
  auto* r1 = new QHBoxLayout;
  r1->addWidget(range1Lo_);
  r1->addWidget(new QLabel("to"));
  r1->addWidget(range1Hi_);
  rangeLayout->addRow("Range 1", r1);
  range2Enabled_ = new QCheckBox("Range 2");
  range2Enabled_->setObjectName("range2Enabled");
  range2Enabled_->setToolTip("A second target range, e.g. both the low and the high amplitudes of a salt boundary.");
  range2Lo_ = makeDouble("range2Lo", -1e9, 1e9, 1.0, 3, loTip);
  range2Hi_ = makeDouble("range2Hi", -1e9, 1e9, 1.0, 3, hiTip);
  auto* r2 = new QHBoxLayout;
  r2->addWidget(range2Lo_);
  r2->addWidget(new QLabel("to"));
  r2->addWidget(range2Hi_);
  rangeLayout->addRow(range2Enabled_, r2);
  histogram_ = new HistogramPlot;
  histogram_->setObjectName("histogram");
  rangeLayout->addRow(histogram_);
  top->addWidget(rangeBox);

  // --- Table C.1 / C.2 parameters ---
  paramsBox_ = new QGroupBox("Parameters");
  auto* form = new QFormLayout(paramsBox_);
  form->setVerticalSpacing(2);
  expand_ = new QCheckBox("Expand Mesh");
  expand_->setObjectName("expand");
  form->addRow(expand_);
  permeability_ = makeDouble("permeability", 0.0, 1.0, 0.05, 2,
                             "Surface Permeability: data-aware surface smoothing (C.5.2). 0.0 disables it; 1.0 "
                             "lets the mesh pass through all target voxels. 0.5-0.8 usually works. Default 0.7.");
  form->addRow("Surface Permeability", permeability_);
  elasticity_ = makeDouble("elasticity", 0.0, 1.0, 0.05, 2,
                           "Elasticity of the bounding mesh (C.5.1): 0.0 = stiff and smooth, 1.0 = flexible, "
                           "captures more detail but reaches further into gaps. Default 0.5.");
  form->addRow("Elasticity", elasticity_);
  constraint_ = new QComboBox;
  constraint_->setObjectName("constraint");
  constraint_->addItem("None", int(DeformationConstraint::None));
  constraint_->addItem("No Time Deformation", int(DeformationConstraint::NoTime));
  constraint_->addItem("No Inline and Crossline Deformation", int(DeformationConstraint::TimeOnly));
  constraint_->setToolTip("Deformation Constraints (C.5.4): restricts how the mesh deforms relative to the "
                          "volume. No Time Deformation moves only in inline/crossline; No Inline and Crossline "
                          "Deformation moves only in time/depth (single-Z output from a single-Z basis).");
  form->addRow("Deformation Constraints", constraint_);
  zScale_ = makeDouble("zScale", 0.01, 100.0, 0.1, 2,
                       "Z Deformation Scale (C.5.5): how fast the mesh deforms along Z relative to X and Y, "
                       "e.g. 2.0 = twice as fast. Only with Deformation Constraints = None. Default 1.0.");
  form->addRow("Z Deformation Scale", zScale_);
  solidBoundary_ = new QCheckBox("Solid Volume Boundary");
  solidBoundary_->setObjectName("solidBoundary");
  solidBoundary_->setToolTip("The sides of the target volume count as target voxels, so the mesh cannot "
                             "expand beyond the volume bounds. Default On.");
  form->addRow(solidBoundary_);
  preventIntersections_ = new QCheckBox("Prevent Intersections");
  preventIntersections_->setObjectName("preventIntersections");
  preventIntersections_->setToolTip("Stops the mesh from passing through itself (C.5.3). Slows the "
                                    "pre-processing; try Show Intersections first. Default Off.");
  form->addRow(preventIntersections_);
  // Not in Table C.1: the engine's opt-in local guard radius (DeformParams::localGuardRadius),
  // a refinement of Prevent Intersections, so it only acts (and is enabled) with it.
  localGuardRadius_ = new QCheckBox("Local Guard Radius");
  localGuardRadius_->setObjectName("localGuardRadius");
  localGuardRadius_->setToolTip("Prevent Intersections measures closeness by the local vertex spacing instead of the "
                                "basis' edge length, so a contracting mesh (e.g. the volume box) keeps moving "
                                "instead of stalling once its vertices draw closer. Not in the thesis. "
                                "Only with Prevent Intersections. Default Off.");
  form->addRow(localGuardRadius_);
  // Not in Table C.1: the engine's opt-in fold guard (docs/deformation.md "Decisions"), for a
  // coarse basis far from the target such as the volume box. Off = the thesis model.
  preventFolding_ = new QCheckBox("Prevent Folding");
  preventFolding_->setObjectName("preventFolding");
  preventFolding_->setToolTip("Limits the inward push to a fraction of the local edge length and spreads vertices "
                              "along the surface, so a coarse basis painted far from the target (or the volume box) "
                              "contracts without folding. Takes more steps. Not used for draping. Default Off.");
  form->addRow(preventFolding_);
  snapUp_ = makeSnapCombo("snapUp", "Snap Up: snapping for vertices whose normal points up when they become "
                                    "fixed: to the nearest Peak or Trough of the trace. Default None.");
  form->addRow("Snap Up", snapUp_);
  snapDown_ = makeSnapCombo("snapDown", "Snap Down: snapping for vertices whose normal points down when they "
                                        "become fixed: to the nearest Peak or Trough. Default None.");
  form->addRow("Snap Down", snapDown_);
  snapFwd_ = makeDouble("snapFwd", 0.0, 100.0, 0.5, 1,
                        "Snap Fwd Window: voxels searched forward from a vertex when snapping. Default 8.0.");
  form->addRow("Snap Fwd Window", snapFwd_);
  snapBwd_ = makeDouble("snapBwd", 0.0, 100.0, 0.5, 1,
                        "Snap Bwd Window: voxels searched backward from a vertex when snapping. Default 2.0.");
  form->addRow("Snap Bwd Window", snapBwd_);
  maxSteps_ = new QSpinBox;
  maxSteps_->setObjectName("maxSteps");
  maxSteps_->setRange(1, 100000);
  maxSteps_->setToolTip("Run stops after this many iterations, or earlier once no vertex moves more than "
                        "1/1000 voxel. Default 1000.");
  form->addRow("Step Limit", maxSteps_);
  top->addWidget(paramsBox_);
  top->addStretch(1);
  scroll->setWidget(content);
  // Room for the content and its vertical scroll bar by default (sizeHint), but a small
  // window (e.g. --size 800x600) may squeeze the panel: it then scrolls sideways too.
  scroll->setMinimumWidth(240);
  outer->addWidget(scroll, 1);

  // --- run (pinned below the scrolling part) ---
  auto* runSection = new QFrame;
  runSection->setObjectName("runSection");
  runSection->setFrameShape(QFrame::StyledPanel);
  top = new QVBoxLayout(runSection);
  top->setContentsMargins(4, 4, 4, 4);
  top->setSpacing(3);
  outer->addWidget(runSection, 0);
  auto* runRow = new QHBoxLayout;
  runButton_ = new QPushButton("Run");
  runButton_->setObjectName("runButton");
  runButton_->setToolTip("Pre-compute the deformation to convergence (Ctrl+R); then scrub the steps slider.");
  cancelButton_ = new QPushButton("Cancel");
  cancelButton_->setObjectName("cancelButton");
  cancelButton_->setToolTip("Stop the running pre-computation (Esc); the steps computed so far stay available.");
  runRow->addWidget(runButton_);
  runRow->addWidget(cancelButton_);
  top->addLayout(runRow);
  progress_ = new QProgressBar;
  progress_->setObjectName("progress");
  progress_->setRange(0, 1000);
  progress_->setValue(0);
  progress_->setTextVisible(true);
  progress_->setFormat(kNotRunText);
  progress_->setToolTip("Progress of Run; Cancel (Esc) stops it and keeps the steps computed so far.");
  top->addWidget(progress_);

  // --- steps (C.5.6) and tighten (C.5.7) ---
  stepPlot_ = new StepPlot;
  stepPlot_->setObjectName("stepPlot");
  top->addWidget(stepPlot_);
  stepsLabel_ = new QLabel("Wrapping Steps");
  top->addWidget(stepsLabel_);
  auto* stepsRow = new QHBoxLayout;
  stepsSlider_ = new QSlider(Qt::Horizontal);
  stepsSlider_->setObjectName("stepsSlider");
  stepsSlider_->setRange(0, 0);
  stepsSlider_->setToolTip("After Run, scrub through the cached deformation steps (no recomputation). "
                           "Disabled until the process has been run. Default 0. Keys: Ctrl+Left / Ctrl+Right "
                           "previous / next step, Ctrl+Home / Ctrl+End first / last.");
  stepsSpin_ = new QSpinBox;
  stepsSpin_->setObjectName("stepsSpin");
  stepsSpin_->setRange(0, 0);
  stepsSpin_->setToolTip("Type a step number directly (useful for large meshes).");
  stepsSpin_->setKeyboardTracking(false);
  stepsRow->addWidget(stepsSlider_, 1);
  stepsRow->addWidget(stepsSpin_);
  top->addLayout(stepsRow);
  tightenButton_ = new QPushButton("Tighten Mesh");
  tightenButton_->setObjectName("tightenButton");
  tightenButton_->setToolTip("Pulls the unfixed parts of the shown mesh slightly more taut; click repeatedly "
                             "for more tension (Ctrl+T). Disabled until the process has been run.");
  top->addWidget(tightenButton_);

  setParams(DeformParams{});

  connect(processCombo_, &QComboBox::currentIndexChanged, this, [this](int i) {
    setMode(i == 0 ? ProcessMode::Wrapping : ProcessMode::Draping, true);
  });
  connect(paintButton_, &QPushButton::clicked, this, [this] {
    if (mode_ == ProcessMode::Wrapping) emit paintRequested();
    else openRangeWindow();
  });
  connect(boxButton_, &QPushButton::clicked, this, &ProcessPanel::basisFromBoxRequested);
  connect(runButton_, &QPushButton::clicked, this, &ProcessPanel::runRequested);
  connect(cancelButton_, &QPushButton::clicked, this, &ProcessPanel::cancelRequested);
  connect(tightenButton_, &QPushButton::clicked, this, &ProcessPanel::tightenRequested);
  connect(stepsSlider_, &QSlider::valueChanged, this, [this](int v) {
    {
      QSignalBlocker b(stepsSpin_);
      stepsSpin_->setValue(v);
    }
    stepPlot_->setCurrentStep(v);
    emit stepChanged(v);
  });
  connect(stepsSpin_, &QSpinBox::valueChanged, stepsSlider_, &QSlider::setValue);
  for (auto* s : {permeability_, elasticity_, zScale_, snapFwd_, snapBwd_})
    connect(s, &QDoubleSpinBox::valueChanged, this, &ProcessPanel::parametersChanged);
  for (auto* c : {expand_, solidBoundary_, preventIntersections_, localGuardRadius_, preventFolding_})
    connect(c, &QCheckBox::toggled, this, &ProcessPanel::parametersChanged);
  for (auto* c : {constraint_, snapUp_, snapDown_})
    connect(c, &QComboBox::currentIndexChanged, this, &ProcessPanel::parametersChanged);
  connect(maxSteps_, &QSpinBox::valueChanged, this, &ProcessPanel::parametersChanged);
  connect(constraint_, &QComboBox::currentIndexChanged, this, &ProcessPanel::updateEnabled);
  connect(preventIntersections_, &QCheckBox::toggled, this, &ProcessPanel::updateEnabled);
  for (auto* s : {range1Lo_, range1Hi_, range2Lo_, range2Hi_})
    connect(s, &QDoubleSpinBox::valueChanged, this, [this] {
      updateRangePreview();
      emit rangesChanged();
    });
  connect(range2Enabled_, &QCheckBox::toggled, this, [this] {
    updateEnabled();
    updateRangePreview();
    emit rangesChanged();
  });
  setMode(ProcessMode::Wrapping, true);
}

void ProcessPanel::setMode(ProcessMode mode, bool applyDefaults) {
  mode_ = mode;
  const bool wrap = mode == ProcessMode::Wrapping;
  {
    QSignalBlocker b(processCombo_);
    processCombo_->setCurrentIndex(wrap ? 0 : 1);
  }
  expand_->setText(wrap ? "Expand Mesh" : "Raise Mesh");
  expand_->setToolTip(wrap ? "When checked, the mesh expands instead of contracting. Default Off."
                           : "When checked, the mesh moves upward instead of downward. Default Off.");
  paintButton_->setText(wrap ? "Paint Initial Bounding Mesh..." : "Set Target Voxel Range...");
  paintButton_->setToolTip(wrap ? "Opens the Mesh Painter window, where an initial bounding mesh can be created (Ctrl+P)."
                                : "Opens a window with which the range of target voxel values can be set.");
  boxButton_->setText(wrap ? "Basis from Volume Box" : "Initial Surface at Volume Top");
  boxButton_->setToolTip(wrap ? "Use a box just inside the volume bounds as the bounding mesh (no painting; Ctrl+B)."
                              : "Use a flat surface one voxel below the top of the volume as the initial "
                                "surface (one vertex per column; Ctrl+B); drape it down onto the target.");
  stepsLabel_->setText(wrap ? "Wrapping Steps" : "Draping Steps");
  if (applyDefaults) {
    setParams(wrap ? DeformParams{} : DeformParams::drapingDefaults());
    if (!wrap) setRaiseMesh(false);  // Table C.2: Raise Mesh Off
  }
  updateEnabled();
  emit modeChanged(mode);
}

DeformParams ProcessPanel::params() const {
  DeformParams p = mode_ == ProcessMode::Wrapping ? DeformParams{} : DeformParams::drapingDefaults();
  // Draping: the checkbox is Raise Mesh, which winds the basis (orientForDraping); the sheet
  // always moves along +normal, the CLI's convention (cmd_drape.cpp).
  p.expand = mode_ == ProcessMode::Wrapping ? expand_->isChecked() : true;
  p.permeability = permeability_->value();
  p.elasticity = elasticity_->value();
  p.constraint = DeformationConstraint(constraint_->currentData().toInt());
  p.zScale = zScale_->value();
  p.solidBoundary = solidBoundary_->isChecked();
  p.preventIntersections = preventIntersections_->isChecked();
  p.localGuardRadius = localGuardRadius_->isChecked();
  if (preventFolding_->isChecked()) p.enableFoldGuard();
  p.snapUp = SnapMode(snapUp_->currentData().toInt());
  p.snapDown = SnapMode(snapDown_->currentData().toInt());
  p.snapFwd = snapFwd_->value();
  p.snapBwd = snapBwd_->value();
  p.maxSteps = maxSteps_->value();
  return p;
}

bool ProcessPanel::raiseMesh() const { return mode_ == ProcessMode::Draping && expand_->isChecked(); }

void ProcessPanel::setRaiseMesh(bool raise) {
  if (mode_ == ProcessMode::Draping) expand_->setChecked(raise);
}

void ProcessPanel::setParams(const DeformParams& p) {
  if (mode_ == ProcessMode::Wrapping) expand_->setChecked(p.expand);
  permeability_->setValue(p.permeability);
  elasticity_->setValue(p.elasticity);
  constraint_->setCurrentIndex(constraint_->findData(int(p.constraint)));
  zScale_->setValue(p.zScale);
  solidBoundary_->setChecked(p.solidBoundary);
  preventIntersections_->setChecked(p.preventIntersections);
  localGuardRadius_->setChecked(p.localGuardRadius);
  preventFolding_->setChecked(p.foldGuard());
  snapUp_->setCurrentIndex(snapUp_->findData(int(p.snapUp)));
  snapDown_->setCurrentIndex(snapDown_->findData(int(p.snapDown)));
  snapFwd_->setValue(p.snapFwd);
  snapBwd_->setValue(p.snapBwd);
  maxSteps_->setValue(p.maxSteps);
  updateEnabled();
}

Classifier ProcessPanel::classifier() const {
  TargetRange first{range1Lo_->value(), range1Hi_->value()};
  std::optional<TargetRange> second;
  if (range2Enabled_->isChecked()) second = TargetRange{range2Lo_->value(), range2Hi_->value()};
  return Classifier(first, second);  // throws ValueError for an inverted range
}

void ProcessPanel::setTargetRanges(TargetRange first, std::optional<TargetRange> second) {
  QSignalBlocker b1(range1Lo_), b2(range1Hi_), b3(range2Lo_), b4(range2Hi_), b5(range2Enabled_);
  range1Lo_->setValue(first.lo);
  range1Hi_->setValue(first.hi);
  range2Enabled_->setChecked(second.has_value());
  if (second) {
    range2Lo_->setValue(second->lo);
    range2Hi_->setValue(second->hi);
  }
  updateEnabled();
  updateRangePreview();
}

void ProcessPanel::setHistogram(const Histogram& h) {
  histogram_->setHistogram(h);
  // Spin box steps follow the data: integer volumes step by 1, float volumes by 1/100 of the range.
  const double span = h.hi - h.lo;
  const double step = span > 0 && span < 50 ? std::pow(10.0, std::floor(std::log10(span)) - 2) : 1.0;
  for (auto* s : {range1Lo_, range1Hi_, range2Lo_, range2Hi_}) s->setSingleStep(step);
  updateRangePreview();
}

void ProcessPanel::setBasisAvailable(bool available, const QString& description) {
  basisAvailable_ = available;
  basisLabel_->setText(description);
  updateEnabled();
}

void ProcessPanel::setRunning(bool running) {
  running_ = running;
  if (running) {
    progress_->setValue(0);
    progress_->setFormat("starting...");
  } else {
    // Ended without steps (failed): say so instead of a stale percentage; setSteps follows otherwise.
    progress_->setValue(0);
    progress_->setFormat(kNotRunText);
  }
  updateEnabled();
}

void ProcessPanel::setProgress(double fraction, const QString& stage) {
  progress_->setValue(int(std::clamp(fraction, 0.0, 1.0) * 1000));
  progress_->setFormat(stage.isEmpty() ? QString("%p%") : stage + "  %p%");
}

void ProcessPanel::setSteps(int count, int current, std::vector<StepStats> stats) {
  stepCount_ = std::max(0, count);
  stepPlot_->setStats(std::move(stats));
  const int last = std::max(0, stepCount_ - 1);
  {
    QSignalBlocker b1(stepsSlider_), b2(stepsSpin_);
    stepsSlider_->setRange(0, last);
    stepsSpin_->setRange(0, last);
    stepsSlider_->setValue(std::clamp(current, 0, last));
    stepsSpin_->setValue(std::clamp(current, 0, last));
  }
  stepPlot_->setCurrentStep(stepsSlider_->value());
  progress_->setValue(1000);
  progress_->setFormat(QString("%1 steps cached").arg(last));
  updateEnabled();
}

void ProcessPanel::clearSteps() {
  stepCount_ = 0;
  {
    QSignalBlocker b1(stepsSlider_), b2(stepsSpin_);
    stepsSlider_->setRange(0, 0);
    stepsSpin_->setRange(0, 0);
    stepsSlider_->setValue(0);
    stepsSpin_->setValue(0);
  }
  stepPlot_->setStats({});
  // The old steps are gone (new basis, new target, ...): never show "N steps cached" for them.
  if (!running_) {
    progress_->setValue(0);
    progress_->setFormat(kNotRunText);
  }
  updateEnabled();
}

QWidget* ProcessPanel::openRangeWindow() {
  auto* dlg = new QDialog(this);
  dlg->setObjectName("rangeWindow");
  dlg->setWindowTitle("Set Target Voxel Range");
  dlg->setAttribute(Qt::WA_DeleteOnClose);
  auto* form = new QFormLayout(dlg);
  auto* plot = new HistogramPlot;
  plot->setHistogram(histogram_->histogram());
  plot->setMinimumSize(420, 140);
  form->addRow(plot);
  auto copy = [](QDoubleSpinBox* from, const char* name) {
    auto* s = makeDouble(name, from->minimum(), from->maximum(), from->singleStep(), from->decimals(), from->toolTip());
    s->setValue(from->value());
    return s;
  };
  auto* lo1 = copy(range1Lo_, "dlgRange1Lo");
  auto* hi1 = copy(range1Hi_, "dlgRange1Hi");
  auto* on2 = new QCheckBox("Range 2");
  on2->setChecked(range2Enabled_->isChecked());
  auto* lo2 = copy(range2Lo_, "dlgRange2Lo");
  auto* hi2 = copy(range2Hi_, "dlgRange2Hi");
  auto row = [](QWidget* a, QWidget* b) {
    auto* h = new QHBoxLayout;
    h->addWidget(a);
    h->addWidget(new QLabel("to"));
    h->addWidget(b);
    return h;
  };
  form->addRow("Range 1", row(lo1, hi1));
  form->addRow(on2, row(lo2, hi2));
  auto preview = [=] {
    std::optional<TargetRange> second;
    if (on2->isChecked()) second = TargetRange{lo2->value(), hi2->value()};
    plot->setRanges(TargetRange{lo1->value(), hi1->value()}, second);
    lo2->setEnabled(on2->isChecked());
    hi2->setEnabled(on2->isChecked());
  };
  for (auto* s : {lo1, hi1, lo2, hi2}) connect(s, &QDoubleSpinBox::valueChanged, dlg, preview);
  connect(on2, &QCheckBox::toggled, dlg, preview);
  preview();
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  form->addRow(buttons);
  connect(buttons, &QDialogButtonBox::rejected, dlg, &QDialog::reject);
  connect(buttons, &QDialogButtonBox::accepted, dlg, [=, this] {
    std::optional<TargetRange> second;
    if (on2->isChecked()) second = TargetRange{lo2->value(), hi2->value()};
    setTargetRanges(TargetRange{lo1->value(), hi1->value()}, second);
    emit rangesChanged();
    dlg->accept();
  });
  dlg->show();
  return dlg;
}

int ProcessPanel::currentStep() const { return stepsSlider_->value(); }

void ProcessPanel::setCurrentStep(int step) { stepsSlider_->setValue(step); }

void ProcessPanel::updateEnabled() {
  const bool idle = !running_;
  const bool wrap = mode_ == ProcessMode::Wrapping;
  paintButton_->setEnabled(idle);
  boxButton_->setEnabled(idle);
  paramsBox_->setEnabled(idle);
  range1Lo_->setEnabled(idle);
  range1Hi_->setEnabled(idle);
  range2Enabled_->setEnabled(idle);
  range2Lo_->setEnabled(idle && range2Enabled_->isChecked());
  range2Hi_->setEnabled(idle && range2Enabled_->isChecked());
  // Z Deformation Scale only acts with constraint None (C.5.5).
  zScale_->setEnabled(DeformationConstraint(constraint_->currentData().toInt()) == DeformationConstraint::None);
  // Local Guard Radius only changes what Prevent Intersections does (it keeps its state).
  localGuardRadius_->setEnabled(preventIntersections_->isChecked());
  runButton_->setEnabled(idle && basisAvailable_);
  cancelButton_->setEnabled(running_);
  // Table C.1/C.2: the steps slider and Tighten Mesh are disabled until the process has run.
  const bool haveSteps = idle && stepCount_ > 0;
  stepsSlider_->setEnabled(haveSteps);
  stepsSpin_->setEnabled(haveSteps);
  tightenButton_->setEnabled(haveSteps);
  (void)wrap;
}

void ProcessPanel::updateRangePreview() {
  std::optional<TargetRange> second;
  if (range2Enabled_->isChecked()) second = TargetRange{range2Lo_->value(), range2Hi_->value()};
  histogram_->setRanges(TargetRange{range1Lo_->value(), range1Hi_->value()}, second);
}

}  // namespace surfwrap::gui
