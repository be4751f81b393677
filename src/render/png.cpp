// PNG output: encode in memory with stb_image_write, then write atomically.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <string>
#include <system_error>
#include <vector>

#include "bbw/error.hpp"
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
  auto* out = static_cast<std::vector<unsigned char>*>(context);
  const auto* bytes = static_cast<const unsigned char*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

std::string errno_message(int error) {
  return std::generic_category().message(error);
}

// Writes bytes to a unique temporary file beside path, then renames it into place, so
// readers never see a half-written file. The temporary is removed on every failure.
void write_atomic(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::string name = path + ".tmp-XXXXXX";
  const int fd = mkstemp(name.data());
  if (fd < 0) throw Error(path + ": cannot write: " + errno_message(errno));
  auto fail = [&](const std::string& what, int error) {
    if (fd >= 0) close(fd);
    unlink(name.c_str());
    throw Error(path + ": " + what + ": " + errno_message(error));
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write", errno);
    }
    done += static_cast<std::size_t>(n);
  }
  fchmod(fd, 0644);  // mkstemp creates 0600; images are meant to be shared
  if (close(fd) != 0) {
    const int error = errno;
    unlink(name.c_str());
    throw Error(path + ": cannot write: " + errno_message(error));
  }
  if (std::rename(name.c_str(), path.c_str()) != 0) {
    const int error = errno;
    unlink(name.c_str());
    throw Error(path + ": cannot rename the temporary file into place: " + errno_message(error));
  }
}

}  // namespace

void write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0)
    throw InvalidInput(path + ": cannot write an empty image (" + std::to_string(image.width) +
                       " x " + std::to_string(image.height) + ")");
  if (image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InvalidInput(path + ": image pixel buffer does not match its size");
  std::vector<unsigned char> png;
  if (!stbi_write_png_to_func(append_bytes, &png, image.width, image.height, 3, image.rgb.data(),
                              image.width * 3))
    throw Error(path + ": PNG encoding failed");
  write_atomic(path, png);
}

}  // namespace bbw
