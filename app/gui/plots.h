#pragma once
// Small QPainter plots where a picture says more than numbers: the target histogram with
// the chosen ranges shaded (thesis C.3.1.1) and the per-step convergence plot above the
// steps slider (fixed-vertex fraction and mean motion of each cached step).
#include <optional>
#include <vector>

#include <QWidget>

#include "surfwrap/core/classification.h"
#include "surfwrap/core/histogram.h"
#include "surfwrap/deform/wrap_session.h"

namespace surfwrap::gui {

class HistogramPlot : public QWidget {
  Q_OBJECT
public:
  explicit HistogramPlot(QWidget* parent = nullptr);
  void setHistogram(const Histogram& h);
  void setRanges(std::optional<TargetRange> first, std::optional<TargetRange> second);
  const Histogram& histogram() const { return hist_; }
  QSize sizeHint() const override { return {260, 64}; }

protected:
  void paintEvent(QPaintEvent*) override;

private:
  Histogram hist_;
  std::optional<TargetRange> first_, second_;
};

class StepPlot : public QWidget {
  Q_OBJECT
public:
  explicit StepPlot(QWidget* parent = nullptr);
  void setStats(std::vector<StepStats> stats);
  void setCurrentStep(int step);
  const std::vector<StepStats>& stats() const { return stats_; }
  QSize sizeHint() const override { return {260, 76}; }

protected:
  void paintEvent(QPaintEvent*) override;

private:
  std::vector<StepStats> stats_;
  int current_ = 0;
};

}  // namespace surfwrap::gui
