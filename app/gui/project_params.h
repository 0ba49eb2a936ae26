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

/// Draping parameters plus the Raise Mesh state: "expand" is always on (the basis faces the
/// drape direction, as in `surfwrap drape`) and the word "raise" holds the checkbox.
ParamWords drapingParamsToWords(const DeformParams& p, bool raise);

struct DrapingParams {
  DeformParams params;  ///< expand = true
  bool raise = false;   ///< Raise Mesh
};
/// Reads drapingParamsToWords output, and draping words saved before the window followed the
/// CLI's convention (no "raise" word): there "expand" meant Raise Mesh and the basis normals
/// always pointed up, so Snap Up was the mode a downward drape used; it moves to Snap Down
/// (and Snap Down, which never applied, to Snap Up) so the old project drapes as before.
DrapingParams drapingParamsFromWords(const ParamWords& words, DeformParams base);

}  // namespace surfwrap::gui
