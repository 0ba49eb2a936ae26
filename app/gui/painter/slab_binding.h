#pragma once
// Couples a RangeSlider to the painter model: every thumb drag, band drag and arrow-key step
// is a model call (PainterModel::setBound / shiftRange / stepBound), so the slab rules of
// thesis 3.5.2.1 (cell grid, upper-end exception, lower <= upper) live only in the model.
#include "painter/range_slider.h"
#include "surfwrap/painter/painter_model.h"

namespace painter_gui {

/// Installs the rules and label function for the model's current orientation (read at
/// call time) and shows the model's state.
void bindRangeSlider(RangeSlider& slider, surfwrap::painter::PainterModel& model);
/// Re-reads axis, range and current slice of the model's orientation into the slider.
void syncRangeSlider(RangeSlider& slider, const surfwrap::painter::PainterModel& model);

}  // namespace painter_gui
