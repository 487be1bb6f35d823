// An 8-bit RGBA image in memory, row 0 at the top (the order of PNG files and
// of the frames the renderer produces).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sculpt {

/// One pixel: red, green, blue, alpha, 0..255 (sRGB-encoded colour).
using Rgba8 = std::array<std::uint8_t, 4>;

/// A width x height image, 4 bytes a pixel, rows top to bottom.
struct Image {
  int width = 0;                    ///< pixels, >= 0
  int height = 0;                   ///< pixels, >= 0
  std::vector<std::uint8_t> rgba;   ///< width * height * 4 bytes, row 0 first

  /// Resizes to w x h pixels (contents unspecified).
  void resize(int w, int h) {
    width = w;
    height = h;
    rgba.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4);
  }
  /// The pixel at column x (0 left), row y (0 top); x, y must be inside.
  Rgba8 at(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                           static_cast<std::size_t>(x)) * 4;
    return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
  }
  /// True when (x, y) is a pixel of the image.
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
};

}  // namespace sculpt
