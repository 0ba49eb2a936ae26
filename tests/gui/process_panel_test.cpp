// Process panel (thesis Table C.1 / C.2): defaults, ranges, tooltips and disabled states.
#include <QCheckBox>
#include <QComboBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>
#include <QSpinBox>
#include <QTest>

#include <gtest/gtest.h>

#include "process_panel.h"

using namespace surfwrap;
using namespace surfwrap::gui;

namespace {
template <class T> T* child(ProcessPanel& p, const char* name) {
  T* w = p.findChild<T*>(name);
  EXPECT_NE(w, nullptr) << name;
  return w;
}
}  // namespace

TEST(ProcessPanel, WrappingDefaultsAreTableC1) {
  ProcessPanel p;
  EXPECT_EQ(p.mode(), ProcessMode::Wrapping);
  EXPECT_FALSE(child<QCheckBox>(p, "expand")->isChecked());            // Expand Mesh: Off
  EXPECT_DOUBLE_EQ(child<QDoubleSpinBox>(p, "permeability")->value(), 0.7);
  EXPECT_DOUBLE_EQ(child<QDoubleSpinBox>(p, "elasticity")->value(), 0.5);
  EXPECT_EQ(child<QComboBox>(p, "constraint")->currentText(), "None");
  EXPECT_DOUBLE_EQ(child<QDoubleSpinBox>(p, "zScale")->value(), 1.0);
  EXPECT_TRUE(child<QCheckBox>(p, "solidBoundary")->isChecked());      // On
  EXPECT_FALSE(child<QCheckBox>(p, "preventIntersections")->isChecked());
  EXPECT_FALSE(child<QCheckBox>(p, "preventFolding")->isChecked());  // not in C.1: the thesis model by default
  EXPECT_FALSE(p.params().foldGuard());
  EXPECT_FALSE(child<QCheckBox>(p, "localGuardRadius")->isChecked());  // not in C.1 either: the thesis radius
  EXPECT_FALSE(p.params().localGuardRadius);
  EXPECT_EQ(child<QComboBox>(p, "snapUp")->currentText(), "None");
  EXPECT_EQ(child<QComboBox>(p, "snapDown")->currentText(), "None");
  EXPECT_DOUBLE_EQ(child<QDoubleSpinBox>(p, "snapFwd")->value(), 8.0);
  EXPECT_DOUBLE_EQ(child<QDoubleSpinBox>(p, "snapBwd")->value(), 2.0);
  EXPECT_EQ(child<QSlider>(p, "stepsSlider")->value(), 0);              // Wrapping Steps default 0
  const DeformParams d = p.params();
  const DeformParams ref;
  EXPECT_EQ(d.expand, ref.expand);
  EXPECT_EQ(d.constraint, ref.constraint);
  EXPECT_EQ(d.solidBoundary, ref.solidBoundary);
  EXPECT_DOUBLE_EQ(d.permeability, ref.permeability);
  EXPECT_DOUBLE_EQ(d.elasticity, ref.elasticity);
}

TEST(ProcessPanel, DrapingDefaultsAreTableC2AndLabelsChange) {
  ProcessPanel p;
  p.setMode(ProcessMode::Draping);
  EXPECT_EQ(child<QComboBox>(p, "constraint")->currentText(), "No Inline and Crossline Deformation");
  EXPECT_EQ(p.params().constraint, DeformationConstraint::TimeOnly);
  EXPECT_EQ(child<QCheckBox>(p, "expand")->text(), "Raise Mesh");
  EXPECT_DOUBLE_EQ(p.params().permeability, 0.7);
  EXPECT_DOUBLE_EQ(p.params().snapFwd, 8.0);
  p.setMode(ProcessMode::Wrapping);
  EXPECT_EQ(child<QCheckBox>(p, "expand")->text(), "Expand Mesh");
  EXPECT_EQ(p.params().constraint, DeformationConstraint::None);
}

TEST(ProcessPanel, RangesClampToTheThesisLimits) {
  ProcessPanel p;
  auto* perm = child<QDoubleSpinBox>(p, "permeability");
  auto* elas = child<QDoubleSpinBox>(p, "elasticity");
  EXPECT_DOUBLE_EQ(perm->minimum(), 0.0);
  EXPECT_DOUBLE_EQ(perm->maximum(), 1.0);
  EXPECT_DOUBLE_EQ(elas->minimum(), 0.0);
  EXPECT_DOUBLE_EQ(elas->maximum(), 1.0);
  perm->setValue(1.7);
  elas->setValue(-0.3);
  EXPECT_DOUBLE_EQ(p.params().permeability, 1.0);
  EXPECT_DOUBLE_EQ(p.params().elasticity, 0.0);
  EXPECT_GT(child<QDoubleSpinBox>(p, "zScale")->minimum(), 0.0);  // a zero scale would freeze Z
  EXPECT_NO_THROW(p.params().validate());
}

TEST(ProcessPanel, EveryParameterHasATooltip) {
  ProcessPanel p;
  for (const char* name : {"expand", "permeability", "elasticity", "constraint", "zScale", "solidBoundary",
                           "preventIntersections", "localGuardRadius", "preventFolding", "snapUp", "snapDown", "snapFwd", "snapBwd", "stepsSlider",
                           "tightenButton", "runButton", "paintButton"}) {
    QWidget* w = p.findChild<QWidget*>(name);
    ASSERT_NE(w, nullptr) << name;
    EXPECT_FALSE(w->toolTip().isEmpty()) << name;
  }
}

TEST(ProcessPanel, StepsSliderAndTightenDisabledUntilRun) {
  ProcessPanel p;
  auto* slider = child<QSlider>(p, "stepsSlider");
  auto* spin = child<QSpinBox>(p, "stepsSpin");
  auto* tighten = child<QPushButton>(p, "tightenButton");
  auto* run = child<QPushButton>(p, "runButton");
  auto* cancel = child<QPushButton>(p, "cancelButton");
  EXPECT_FALSE(slider->isEnabled());
  EXPECT_FALSE(spin->isEnabled());
  EXPECT_FALSE(tighten->isEnabled());
  EXPECT_FALSE(run->isEnabled()) << "no basis mesh yet";
  EXPECT_FALSE(cancel->isEnabled());

  p.setBasisAvailable(true, "box");
  EXPECT_TRUE(run->isEnabled());
  p.setRunning(true);
  EXPECT_FALSE(run->isEnabled());
  EXPECT_TRUE(cancel->isEnabled());
  EXPECT_FALSE(child<QDoubleSpinBox>(p, "elasticity")->isEnabled()) << "parameters are locked while running";
  EXPECT_FALSE(slider->isEnabled());

  p.setRunning(false);
  p.setSteps(11, 10, std::vector<StepStats>(11));
  EXPECT_TRUE(slider->isEnabled());
  EXPECT_TRUE(spin->isEnabled());
  EXPECT_TRUE(tighten->isEnabled());
  EXPECT_EQ(slider->maximum(), 10);
  EXPECT_EQ(slider->value(), 10);

  QSignalSpy spy(&p, &ProcessPanel::stepChanged);
  spin->setValue(4);  // the spin box drives the slider and announces the step once
  EXPECT_EQ(slider->value(), 4);
  ASSERT_EQ(spy.count(), 1);
  EXPECT_EQ(spy.at(0).at(0).toInt(), 4);

  p.clearSteps();
  EXPECT_FALSE(slider->isEnabled());
  EXPECT_FALSE(tighten->isEnabled());
}

TEST(ProcessPanel, ZScaleOnlyWithConstraintNone) {
  ProcessPanel p;
  auto* z = child<QDoubleSpinBox>(p, "zScale");
  auto* c = child<QComboBox>(p, "constraint");
  EXPECT_TRUE(z->isEnabled());
  c->setCurrentIndex(1);
  EXPECT_FALSE(z->isEnabled());
  c->setCurrentIndex(0);
  EXPECT_TRUE(z->isEnabled());
}

// Local Guard Radius (DeformParams::localGuardRadius) refines Prevent Intersections: it sits
// right under it and is only enabled while it is checked.
TEST(ProcessPanel, LocalGuardRadiusOnlyWithPreventIntersections) {
  ProcessPanel p;
  auto* pi = child<QCheckBox>(p, "preventIntersections");
  auto* local = child<QCheckBox>(p, "localGuardRadius");
  EXPECT_EQ(local->text(), "Local Guard Radius");
  EXPECT_TRUE(local->toolTip().contains("Not in the thesis")) << local->toolTip().toStdString();
  EXPECT_TRUE(local->toolTip().contains("Default Off")) << local->toolTip().toStdString();
  EXPECT_FALSE(pi->isChecked());
  EXPECT_FALSE(local->isEnabled()) << "Prevent Intersections is off by default";
  pi->setChecked(true);
  EXPECT_TRUE(local->isEnabled());
  pi->setChecked(false);
  EXPECT_FALSE(local->isEnabled());
  DeformParams in;
  in.preventIntersections = true;
  p.setParams(in);
  EXPECT_TRUE(local->isEnabled()) << "setParams enables it with Prevent Intersections";
  in.preventIntersections = false;
  p.setParams(in);
  EXPECT_FALSE(local->isEnabled());
  // Directly under Prevent Intersections in the parameter form.
  auto* form = qobject_cast<QFormLayout*>(pi->parentWidget()->layout());
  ASSERT_NE(form, nullptr);
  int piRow = -1, localRow = -1;
  QFormLayout::ItemRole role;
  form->getWidgetPosition(pi, &piRow, &role);
  form->getWidgetPosition(local, &localRow, &role);
  EXPECT_GE(piRow, 0);
  EXPECT_EQ(localRow, piRow + 1);
  // Running locks it with the other parameters.
  pi->setChecked(true);
  p.setRunning(true);
  EXPECT_FALSE(local->isEnabled());
  p.setRunning(false);
  EXPECT_TRUE(local->isEnabled());
}

TEST(ProcessPanel, LocalGuardRadiusRoundTripsAndMarksParametersChanged) {
  ProcessPanel p;
  auto* local = child<QCheckBox>(p, "localGuardRadius");
  DeformParams in;
  in.preventIntersections = true;
  in.localGuardRadius = true;
  p.setParams(in);
  EXPECT_TRUE(local->isChecked());
  EXPECT_TRUE(p.params().localGuardRadius);
  EXPECT_TRUE(p.params().preventIntersections);
  in.localGuardRadius = false;
  p.setParams(in);
  EXPECT_FALSE(local->isChecked());
  EXPECT_FALSE(p.params().localGuardRadius);
  QSignalSpy changed(&p, &ProcessPanel::parametersChanged);
  local->setChecked(true);  // the user's click: the project becomes dirty
  EXPECT_EQ(changed.count(), 1);
  EXPECT_TRUE(p.params().localGuardRadius);
  // Switching the process resets it with the other parameters to the thesis defaults.
  p.setMode(ProcessMode::Draping);
  EXPECT_FALSE(p.params().localGuardRadius);
  EXPECT_FALSE(local->isChecked());
  p.setMode(ProcessMode::Wrapping);
  EXPECT_FALSE(local->isChecked());
}

TEST(ProcessPanel, ParamsRoundTripAndInvertedRangeIsRefused) {
  ProcessPanel p;
  DeformParams in;
  in.expand = true;
  in.permeability = 0.25;
  in.elasticity = 0.9;
  in.constraint = DeformationConstraint::NoTime;
  in.snapUp = SnapMode::Peak;
  in.snapDown = SnapMode::Trough;
  in.snapFwd = 3.5;
  in.snapBwd = 1.5;
  in.preventIntersections = true;
  in.solidBoundary = false;
  p.setParams(in);
  const DeformParams out = p.params();
  EXPECT_EQ(out.expand, true);
  EXPECT_DOUBLE_EQ(out.permeability, 0.25);
  EXPECT_DOUBLE_EQ(out.elasticity, 0.9);
  EXPECT_EQ(out.constraint, DeformationConstraint::NoTime);
  EXPECT_EQ(out.snapUp, SnapMode::Peak);
  EXPECT_EQ(out.snapDown, SnapMode::Trough);
  EXPECT_DOUBLE_EQ(out.snapFwd, 3.5);
  EXPECT_DOUBLE_EQ(out.snapBwd, 1.5);
  EXPECT_TRUE(out.preventIntersections);
  EXPECT_FALSE(out.solidBoundary);

  p.setTargetRanges(TargetRange{10, 20}, TargetRange{-5, -1});
  Classifier c = p.classifier();
  EXPECT_TRUE(c.isTarget(15));
  EXPECT_TRUE(c.isTarget(-3));
  EXPECT_FALSE(c.isTarget(0));
  child<QDoubleSpinBox>(p, "range1Lo")->setValue(30);  // now 30..20: inverted
  EXPECT_THROW(p.classifier(), ValueError);
}

TEST(ProcessPanel, DrapingSetTargetVoxelRangeOpensAWindowThatAppliesOnOk) {
  ProcessPanel p;
  p.setMode(ProcessMode::Draping);
  p.setTargetRanges(TargetRange{-100, -0.9}, std::nullopt);
  QSignalSpy paint(&p, &ProcessPanel::paintRequested);
  child<QPushButton>(p, "paintButton")->click();
  EXPECT_EQ(paint.count(), 0) << "draping has no Mesh Painter";
  auto* win = p.findChild<QWidget*>("rangeWindow");
  ASSERT_NE(win, nullptr);
  auto* hi = win->findChild<QDoubleSpinBox*>("dlgRange1Hi");
  ASSERT_NE(hi, nullptr);
  hi->setValue(-0.5);
  EXPECT_DOUBLE_EQ(p.classifier().first().hi, -0.9) << "nothing changes before OK";
  auto* ok = win->findChild<QDialogButtonBox*>()->button(QDialogButtonBox::Ok);
  ok->click();
  EXPECT_DOUBLE_EQ(p.classifier().first().hi, -0.5);
}
