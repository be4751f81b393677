// A tiny built-in bitmap font for captions: 5x7 glyphs for printable ASCII (32..126).
#pragma once

#include <cstdint>

namespace bbw::detail {

inline constexpr int kGlyphWidth = 5;
inline constexpr int kGlyphHeight = 7;  // rows of a glyph's bitmap
inline constexpr int kDescent = 2;      // rows below the baseline for g, p, q, y
inline constexpr int kLineHeight = kGlyphHeight + kDescent;

// Seven rows, top first; bit 4 of a row is its leftmost pixel. Characters outside
// 32..126 map to '?'.
const std::uint8_t* glyph(char c);

// Rows between the top of the line and the top of c's bitmap: kDescent for the glyphs with
// descenders, else 0.
int glyph_offset(char c);

}  // namespace bbw::detail
