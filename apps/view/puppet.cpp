#include "puppet.hpp"

#include <stb_image_write.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/io.hpp"

namespace bbw::view {

namespace {

constexpr double kScale = 220.0;                        // pixels per unit
constexpr double kMargin = 24.0;                        // pixels
constexpr double kX0 = -0.75, kY1 = 0.92, kY0 = -1.03;  // the figure's extent (units)

double px(double x) {
  return (x - kX0) * kScale + kMargin;
}
double py(double y) {
  return (kY1 - y) * kScale + kMargin;
}

}  // namespace

int make_puppet(const std::string& prefix) {
  try {
    const Example ex = make_example("gingerbread");
    const int w = static_cast<int>(std::ceil(px(-kX0) + kMargin));
    const int h = static_cast<int>(std::ceil(py(kY0) + kMargin));
    std::vector<unsigned char> rgba(static_cast<std::size_t>(w) * h * 4, 0);
    auto put = [&](int x, int y, int r, int g, int b) {
      unsigned char* p = &rgba[(static_cast<std::size_t>(y) * w + x) * 4];
      p[0] = static_cast<unsigned char>(r);
      p[1] = static_cast<unsigned char>(g);
      p[2] = static_cast<unsigned char>(b);
      p[3] = 255;
    };
    // The figure: its triangles filled, a warm brown shaded from top to bottom.
    for (Eigen::Index t = 0; t < ex.T.rows(); ++t) {
      double X[3], Y[3];
      for (int k = 0; k < 3; ++k) X[k] = px(ex.V(ex.T(t, k), 0)), Y[k] = py(ex.V(ex.T(t, k), 1));
      const int x0 = std::max(0, int(std::floor(std::min({X[0], X[1], X[2]}))));
      const int x1 = std::min(w - 1, int(std::ceil(std::max({X[0], X[1], X[2]}))));
      const int y0 = std::max(0, int(std::floor(std::min({Y[0], Y[1], Y[2]}))));
      const int y1 = std::min(h - 1, int(std::ceil(std::max({Y[0], Y[1], Y[2]}))));
      const double d = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
      if (std::abs(d) < 1e-12) continue;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double cx = x + 0.5, cy = y + 0.5;
          const double a = ((X[1] - cx) * (Y[2] - cy) - (X[2] - cx) * (Y[1] - cy)) / d;
          const double b = ((X[2] - cx) * (Y[0] - cy) - (X[0] - cx) * (Y[2] - cy)) / d;
          if (a < -1e-9 || b < -1e-9 || a + b > 1 + 1e-9) continue;
          const double f = double(y) / h;
          put(x, y, int(190 - 40 * f), int(118 - 30 * f), int(62 - 20 * f));
        }
    }
    // Icing: eyes, a smile, buttons, cuffs and boots; pink cheeks.
    auto disc = [&](double cx, double cy, double r, int cr, int cg, int cb) {
      const double X = px(cx), Y = py(cy), R = r * kScale;
      for (int y = int(Y - R) - 1; y <= int(Y + R) + 1; ++y)
        for (int x = int(X - R) - 1; x <= int(X + R) + 1; ++x)
          if (x >= 0 && y >= 0 && x < w && y < h && std::hypot(x + 0.5 - X, y + 0.5 - Y) <= R &&
              rgba[(static_cast<std::size_t>(y) * w + x) * 4 + 3])
            put(x, y, cr, cg, cb);
    };
    const int W = 250;
    disc(-0.085, 0.70, 0.032, W, W, W);
    disc(0.085, 0.70, 0.032, W, W, W);
    disc(-0.085, 0.70, 0.013, 60, 30, 20);
    disc(0.085, 0.70, 0.013, 60, 30, 20);
    disc(-0.15, 0.60, 0.03, 235, 130, 140);
    disc(0.15, 0.60, 0.03, 235, 130, 140);
    for (int k = 0; k <= 8; ++k) {
      const double a = M_PI * (1.15 + 0.7 * k / 8.0);
      disc(0.12 * std::cos(a), 0.66 + 0.12 * std::sin(a), 0.012, W, W, W);
    }
    for (double y : {0.22, 0.08, -0.06}) disc(0, y, 0.036, 80, 170, 90);
    for (double side : {-1.0, 1.0}) {
      for (int k = 0; k < 5; ++k) disc(side * 0.48, -0.02 + 0.05 * k, 0.012, W, W, W);
      for (int k = 0; k < 5; ++k) disc(side * (0.10 + 0.04 * k), -0.78, 0.012, W, W, W);
    }
    std::vector<unsigned char> png;
    stbi_write_png_to_func(
        [](void* ctx, void* data, int size) {
          auto* out = static_cast<std::vector<unsigned char>*>(ctx);
          out->insert(out->end(), static_cast<unsigned char*>(data),
                      static_cast<unsigned char*>(data) + size);
        },
        &png, w, h, 4, rgba.data(), w * 4);
    if (png.empty()) throw Error(prefix + ".png: cannot encode the PNG");
    write_file_atomic(prefix + ".png", std::string(png.begin(), png.end()));

    // Handles in pixels: the hands, a cage in the head in place of its point, the skeleton.
    Handles H;
    const Eigen::Index nc = ex.H.C.rows();
    H.C.resize(nc + 3, 2);
    for (Eigen::Index i = 0; i < nc; ++i) H.C.row(i) << px(ex.H.C(i, 0)), py(ex.H.C(i, 1));
    H.C.row(nc) << px(-0.13), py(0.58);
    H.C.row(nc + 1) << px(0.13), py(0.58);
    H.C.row(nc + 2) << px(0.0), py(0.80);
    H.P.resize(5);
    H.P << 1, 2, int(nc), int(nc + 1), int(nc + 2);
    H.BE = ex.H.BE;
    H.CE.resize(3, 2);
    H.CE << int(nc), int(nc + 1), int(nc + 1), int(nc + 2), int(nc + 2), int(nc);
    H.CF.resize(0, 3);
    H.PE.resize(0, 2);
    // The head's point is no longer a handle: drop C row 0 (renumber).
    Handles G = H;
    G.C = H.C.bottomRows(H.C.rows() - 1);
    G.P.array() -= 1;
    G.BE.array() -= 1;
    G.CE.array() -= 1;
    write_handles_tgf(prefix + ".tgf", G);
    std::printf("wrote %s.png (%d x %d) and %s.tgf (%d weights)\n", prefix.c_str(), w, h,
                prefix.c_str(), G.num_weights());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bbw view: error: %s\n", e.what());
    return 2;
  }
  return 0;
}

}  // namespace bbw::view
