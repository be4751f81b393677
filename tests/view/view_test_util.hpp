// Shared by the viewer's tests: bbw-view run under xvfb-run with Mesa's software OpenGL,
// and its screenshots (PNG + the viewer's JSON of where things are) read back.
#pragma once

#include <gtest/gtest.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace bbw::view_test {

namespace fs = std::filesystem;

struct ViewRun {
  int code;
  std::string out, err;
};

inline bool have_xvfb() {
  return std::system("command -v xvfb-run > /dev/null 2>&1") == 0;
}

// bbw-view ARGS under xvfb-run, software GL, in dir.
inline ViewRun view(const std::string& args, const fs::path& dir) {
  const std::string cmd = "cd " + dir.string() +
                          " && LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s '-screen 0 1400x1000x24' " +
                          std::string(BBW_VIEW) + " " + args + " > out.txt 2> err.txt";
  const int status = std::system(cmd.c_str());
  auto slurp = [&](const char* name) {
    std::ifstream f(dir / name);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp("out.txt"), slurp("err.txt")};
}

struct Shot {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;
  nlohmann::json meta;  // viewport [x y w h], handles[j].screen, error
  const unsigned char* at(int x, int y) const {
    return &rgb[(static_cast<std::size_t>(y) * w + x) * 3];
  }
  // Not the background (the viewer clears to (43, 46, 54)).
  bool shape(int x, int y) const {
    const unsigned char* p = at(x, y);
    return std::abs(p[0] - 43) + std::abs(p[1] - 46) + std::abs(p[2] - 54) > 40;
  }
  int vx() const { return meta["viewport"][0]; }
  double hx(int j, int k = 0) const { return meta["handles"][j]["screen"][k][0]; }
  double hy(int j, int k = 0) const { return meta["handles"][j]["screen"][k][1]; }
  // Rows of shape pixels in column x (from y0 to y1): their mean.
  double column_centre(int x, int y0 = 0, int y1 = -1) const {
    if (y1 < 0) y1 = h - 1;
    double s = 0;
    int n = 0;
    for (int y = y0; y <= y1; ++y)
      if (shape(x, y)) s += y, ++n;
    return n ? s / n : -1;
  }
  long count_shape() const {
    long n = 0;
    for (int y = 0; y < h; ++y)
      for (int x = vx(); x < w; ++x) n += shape(x, y);
    return n;
  }
};

// Pixels of the scene (right of the panel) whose colours differ by more than 60.
inline long differing(const Shot& a, const Shot& b) {
  long n = 0;
  for (int y = 0; y < std::min(a.h, b.h); ++y)
    for (int x = a.vx(); x < std::min(a.w, b.w); ++x) {
      const unsigned char *p = a.at(x, y), *q = b.at(x, y);
      n += std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 60;
    }
  return n;
}

inline Shot load(const fs::path& png) {
  Shot s;
  int n = 0;
  unsigned char* px = stbi_load(png.string().c_str(), &s.w, &s.h, &n, 3);
  if (!px) {
    ADD_FAILURE() << "cannot read " << png;
    return s;
  }
  s.rgb.assign(px, px + static_cast<std::size_t>(s.w) * s.h * 3);
  stbi_image_free(px);
  std::ifstream f(png.string() + ".json");
  f >> s.meta;
  return s;
}

inline bool is_point_colour(const unsigned char* p) {  // red, or yellow when selected
  return p[0] > 200 && p[2] < 90 && (p[1] < 90 || p[1] > 180);
}
inline bool is_bone_colour(const unsigned char* p) {
  return p[2] > 200 && p[0] < 100;
}
inline bool is_cage_colour(const unsigned char* p) {
  return p[1] > 150 && p[0] < 110 && p[2] < 130;
}

#define NEED_XVFB() \
  if (!have_xvfb()) GTEST_SKIP() << "xvfb-run is not installed (scripts/deps.sh installs it)"

inline void write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

// scripts/screenshots.sh sets BBW_VIEW_SCREENSHOTS to keep the tests' pictures for the docs.
inline void keep(const fs::path& png, const std::string& name) {
  const char* dir = std::getenv("BBW_VIEW_SCREENSHOTS");
  if (!dir || !*dir) return;
  std::error_code ec;
  fs::create_directories(dir, ec);
  fs::copy_file(png, fs::path(dir) / name, fs::copy_options::overwrite_existing, ec);
  EXPECT_FALSE(ec) << "cannot keep " << png << ": " << ec.message();
}

}  // namespace bbw::view_test
