#pragma once
// DeformParams <-> the name/value words of a project file (the io layer sits below deform).
#include <string>
#include <utility>
#include <vector>

#include "surfwrap/deform/params.h"

namespace surfwrap::gui {

using ParamWords = std::vector<std::pair<std::string, std::string>>;

ParamWords paramsToWords(const DeformParams& p);
/// Applies the words on top of `base`; throws ValueError naming the bad parameter (unknown
/// name, malformed number, value out of range per DeformParams::validate).
DeformParams paramsFromWords(const ParamWords& words, DeformParams base);

}  // namespace surfwrap::gui
