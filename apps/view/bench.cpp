#include "bench.hpp"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "viewer.hpp"

namespace bbw::view {

namespace {

// A wavy n x n grid surface in [0,1]^2 with 20 point handles on a 5 x 4 lattice and smooth
// weights (normalised Gaussians of the distance to each handle).
void make_mesh(long vertices, Eigen::MatrixXd& V, Eigen::MatrixXi& F, Handles& H,
               Eigen::MatrixXd& W) {
  const int n = std::max(2, static_cast<int>(std::lround(std::sqrt(double(vertices)))));
  V.resize(static_cast<Eigen::Index>(n) * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = double(i) / (n - 1), y = double(j) / (n - 1);
      V.row(static_cast<Eigen::Index>(j) * n + i) << x, y, 0.05 * std::sin(6 * x) * std::cos(5 * y);
    }
  F.resize(2 * static_cast<Eigen::Index>(n - 1) * (n - 1), 3);
  Eigen::Index f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  const int m = 20;
  H.C.resize(m, 3);
  for (int k = 0; k < m; ++k) H.C.row(k) << 0.1 + 0.2 * (k % 5), 0.125 + 0.25 * (k / 5), 0.0;
  H.P = Eigen::VectorXi::LinSpaced(m, 0, m - 1);
  H.BE.resize(0, 2);
  H.CE.resize(0, 2);
  H.CF.resize(0, 3);
  H.PE.resize(0, 2);
  W.resize(V.rows(), m);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    double s = 0;
    for (int k = 0; k < m; ++k) {
      const double d2 = (V.row(v).head<2>() - H.C.row(k).head<2>()).squaredNorm();
      W(v, k) = std::exp(-d2 / 0.02);
      s += W(v, k);
    }
    W.row(v) /= s;
  }
}

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  return x.empty() ? 0.0 : x[x.size() / 2];
}

}  // namespace

int run_frame_benchmark(Viewer& v, GLFWwindow* window, long vertices) {
  Eigen::MatrixXd V, W;
  Eigen::MatrixXi F;
  Handles H;
  make_mesh(vertices, V, F, H, W);
  v.set_mesh_for_benchmark(V, F, W, H);
  v.colour = ColourMode::blend;
  nlohmann::json out;
  out["vertices"] = V.rows();
  out["triangles"] = F.rows();
  out["handles"] = H.num_weights();
  out["influences"] = kGpuInfluences;
  out["renderer"] = v.scene().renderer();
  out["threads"] = std::thread::hardware_concurrency();
  const int frames = 30;
  for (const bool gpu : {false, true}) {
    v.gpu = gpu;
    std::vector<double> frame_ms, skin_ms;
    for (int f = 0; f < frames + 3; ++f) {
      // Every frame a new pose: the handles sway.
      Pose T(static_cast<std::size_t>(H.num_weights()), Eigen::Affine3d::Identity());
      for (int k = 0; k < H.num_weights(); ++k)
        T[static_cast<std::size_t>(k)] = Eigen::Translation3d(
            0.05 * std::sin(0.3 * f + k), 0.05 * std::cos(0.2 * f + k), 0.02 * std::sin(0.1 * f));
      v.set_pose(T);
      const auto t0 = std::chrono::steady_clock::now();
      glfwPollEvents();
      v.frame();
      glFinish();  // the frame's drawing done, not only queued
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      glfwSwapBuffers(window);
      if (f >= 3) frame_ms.push_back(ms), skin_ms.push_back(v.skin_ms());
    }
    const char* name = gpu ? "gpu" : "cpu";
    out[name] = {{"frame_ms_median", median(frame_ms)},
                 {"skinning_ms_median", median(skin_ms)},
                 {"frames", frames}};
    std::printf(
        "%s skinning: frame %.1f ms median over %d frames (skinning %.1f ms), %ld vertices, %s\n",
        gpu ? "GPU (vertex shader)" : "CPU (bbw::lbs, float, 8 influences)", median(frame_ms),
        frames, median(skin_ms), static_cast<long>(V.rows()), v.scene().renderer().c_str());
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace bbw::view
