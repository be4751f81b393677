// The viewer's own puppet: the bundled gingerbread example drawn as a picture (a figure on a
// transparent background) with handles in its pixel coordinates, for tests and docs.
#pragma once

#include <string>

namespace bbw::view {

// Writes PREFIX.png (RGBA) and PREFIX.tgf: point handles at the hands, a closed triangular
// cage in the head, the example's skeleton (spine, hips, legs). Returns the exit code.
int make_puppet(const std::string& prefix);

}  // namespace bbw::view
