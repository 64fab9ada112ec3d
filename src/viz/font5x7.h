// A 5x7 pixel bitmap font for labels in rendered pictures (plot axes,
// legends, BEV annotations). Digits, upper-case letters and the punctuation
// that numbers and units need; lower-case letters draw as upper-case.
// Torch-free.
#pragma once

#include <cstdint>

namespace sensvla::viz {

constexpr int kGlyphWidth = 5;
constexpr int kGlyphHeight = 7;
constexpr int kGlyphAdvance = 6;  // one column of spacing

// Seven rows, bit 4 = leftmost column; nullptr for characters without a
// glyph (drawn as a box).
const uint8_t* glyph(char c);

}  // namespace sensvla::viz
