// PNG files through libpng: frames and renders are written, tests read them back.
#pragma once

#include <sculpt/image.h>

#include <string>

namespace sculpt {

/// zlib level for frames: fast (about 15 ms for a 1280x720 render here, with
/// no row filter); level 6 takes about four times as long for files up to 20% smaller.
inline constexpr int kPngFrameCompression = 1;

/// Writes `image` as an 8-bit RGBA PNG at `path`, with zlib `compression_level`
/// 0..9. Throws IoError naming the file when it cannot be written.
void write_png(const std::string& path, const Image& image,
               int compression_level = kPngFrameCompression);

/// Reads any PNG (palette, grey, 16-bit, with or without alpha) as 8-bit RGBA.
/// Throws InputError naming the file when it is missing or not a valid PNG.
Image read_png(const std::string& path);

}  // namespace sculpt
