#include "painter/slab_binding.h"

#include <cmath>

namespace painter_gui {

using surfwrap::painter::Bound;
using surfwrap::painter::PainterModel;
using surfwrap::painter::SlabRange;

void bindRangeSlider(RangeSlider& slider, PainterModel& model) {
  PainterModel* m = &model;
  slider.setRangeRule([m](int lo, int hi, RangeSlider::Part moved) {
    const auto o = m->orientation();
    SlabRange r = m->range(o);
    switch (moved) {
      case RangeSlider::Part::Lower: r = m->setBound(o, Bound::Lower, lo); break;
      case RangeSlider::Part::Upper: r = m->setBound(o, Bound::Upper, hi); break;
      default: {
        // The band moves in whole cell layers from where the model has it now.
        const int cells = int(std::lround(double(lo - r.lower) / m->cellSize()));
        if (cells != 0) r = m->shiftRange(o, cells);
        break;
      }
    }
    return std::make_pair(r.lower, r.upper);
  });
  slider.setStepRule([m](RangeSlider::Part part, int dir) {
    const auto o = m->orientation();
    SlabRange r;
    if (part == RangeSlider::Part::Lower)
      r = m->stepBound(o, Bound::Lower, dir);
    else if (part == RangeSlider::Part::Upper)
      r = m->stepBound(o, Bound::Upper, dir);
    else
      r = m->shiftRange(o, dir);
    return std::make_pair(r.lower, r.upper);
  });
  slider.setLabelFunction([m](int s) { return QString::fromStdString(m->sliceLabel(m->orientation(), s)); });
  syncRangeSlider(slider, model);
}

void syncRangeSlider(RangeSlider& slider, const PainterModel& model) {
  const auto o = model.orientation();
  const int axis = surfwrap::painter::normalAxis(o);
  slider.setAxis(model.sliceCount(o), model.cellSize(), model.target().axes()[std::size_t(axis)]);
  const SlabRange r = model.range(o);
  slider.setValues(r.lower, r.upper, model.currentSlice(o));
}

}  // namespace painter_gui
