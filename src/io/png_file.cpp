// PNG writing and reading with libpng.
//
// Writing uses libpng's full API so the zlib level and the row filter can be
// chosen. Frames are written at level 1 with no row filter: on a 1280x720
// render here that takes about 15 ms for 380-490 KB, against 16-20 ms with
// the "sub" filter (no smaller for these frames), 32-36 ms with adaptive
// filters and 65 ms at level 6 (300-540 KB). libpng reports errors by
// longjmp; the jump only crosses libpng's own C frames, back into
// write_rows(), which owns no C++ objects. Bytes go through an OutputFile
// (output_file.h): a temporary file renamed into place, a failed write (disk
// full) named in plain words and its partial file removed. Reading uses libpng's simplified
// API (png_image), which converts any PNG to 8-bit RGBA and needs no setjmp.
#include <sculpt/errors.h>
#include <sculpt/output_file.h>
#include <sculpt/png_file.h>

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace sculpt {
namespace {

struct PngErrorState {
  char message[256] = {0};
};

void on_png_error(png_structp png, png_const_charp msg) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", msg);
  png_longjmp(png, 1);
}

void on_png_warning(png_structp, png_const_charp) {}

// libpng's write callback: bytes into the OutputFile; a failed write stops libpng.
void on_png_write(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<OutputFile*>(png_get_io_ptr(png));
  out->write(std::string_view(reinterpret_cast<const char*>(data), length));
  if (out->failed()) png_error(png, "write failed");
}

void on_png_flush(png_structp) {}

// Writes the rows; returns false (with state.message set) when libpng failed.
// Owns no C++ objects: a longjmp out of libpng lands in the setjmp below.
bool write_rows(OutputFile* file, const Image& image, int level, png_bytep* rows,
                PngErrorState& state) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, on_png_error,
                                            on_png_warning);
  if (png == nullptr) {
    std::snprintf(state.message, sizeof state.message, "libpng could not start");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    if (state.message[0] == 0) std::snprintf(state.message, sizeof state.message, "libpng failed");
    return false;
  }
  png_set_write_fn(png, file, on_png_write, on_png_flush);
  png_set_compression_level(png, level);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, level <= 2 ? PNG_FILTER_NONE : PNG_ALL_FILTERS);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), 8, PNG_COLOR_TYPE_RGB_ALPHA,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE, PNG_FILTER_TYPE_BASE);
  png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

void write_png(const std::string& path, const Image& image, int compression_level) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != static_cast<std::size_t>(image.width) * image.height * 4) {
    throw InputError("cannot write '" + path + "': the image is empty or inconsistent");
  }
  if (compression_level < 0 || compression_level > 9) {
    throw InputError("cannot write '" + path + "': compression level must be 0..9");
  }
  OutputFile file(path, "PNG image");
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(
        image.rgba.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width) * 4);
  }
  PngErrorState state;
  const bool ok = write_rows(&file, image, compression_level, rows.data(), state);
  // A failed write is reported by commit() in plain words (disk full, ...).
  if (!ok && !file.failed()) throw IoError("cannot write PNG image '" + path + "': " + state.message);
  file.commit();
}

Image read_png(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    const std::string why = png.message;
    png_image_free(&png);
    throw InputError("cannot read PNG '" + path + "': " + why);
  }
  png.format = PNG_FORMAT_RGBA;
  Image image;
  image.resize(static_cast<int>(png.width), static_cast<int>(png.height));
  if (!png_image_finish_read(&png, nullptr, image.rgba.data(), 0, nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    throw InputError("cannot read PNG '" + path + "': " + why);
  }
  return image;
}

}  // namespace sculpt
