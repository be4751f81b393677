// A tiny built-in bitmap font for captions: 5x7 glyphs for printable ASCII (32..126).
#pragma once

#include <cstdint>

namespace bbw::detail {

inline constexpr int kGlyphWidth = 5;
inline constexpr int kGlyphHeight = 7;

// Seven rows, top first; bit 4 of a row is its leftmost pixel. Characters outside
// 32..126 map to '?'.
const std::uint8_t* glyph(char c);

}  // namespace bbw::detail
