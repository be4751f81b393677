// PNG output: encode in memory with stb_image_write, then write atomically.
#include <string>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/render.hpp"

// Static linkage keeps stb's symbols private to this file, so another part of the
// program may bundle its own copy.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wshadow"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace bbw {
namespace {

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::string*>(context);
  out->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
}

}  // namespace

void write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0)
    throw InvalidInput(path + ": cannot write an empty image (" + std::to_string(image.width) +
                       " x " + std::to_string(image.height) + ")");
  if (image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InvalidInput(path + ": image pixel buffer does not match its size");
  std::string png;
  if (!stbi_write_png_to_func(append_bytes, &png, image.width, image.height, 3, image.rgb.data(),
                              image.width * 3))
    throw Error(path + ": PNG encoding failed");
  write_file_atomic(path, png);  // the project's one atomic writer (temporary + rename)
}

}  // namespace bbw
