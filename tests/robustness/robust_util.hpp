// Shared helpers of the robustness tests: small meshes and handles written as files, and a
// runner for the bbw command line that bounds its time and reports signals.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Dense>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "io/io_test_util.hpp"

namespace bbw::robust {

using test::TempDir;

// The unit square (times `scale`) as an n by n grid of vertices split into 2(n-1)^2
// counter-clockwise triangles; vertex i + n j is at (i, j) * scale / (n - 1).
struct Grid {
  Eigen::MatrixXd V;  // n^2 by 2
  Eigen::MatrixXi F;  // 2 (n-1)^2 by 3
};
inline Grid grid(int n, double scale = 1.0) {
  Grid g;
  g.V.resize(n * n, 2);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) g.V.row(i + n * j) << scale * i / (n - 1), scale * j / (n - 1);
  g.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = i + n * j, b = a + 1, c = a + n, d = c + 1;
      g.F.row(f++) << a, b, d;
      g.F.row(f++) << a, d, c;
    }
  return g;
}

// The cube [0, scale]^3 as an n^3 vertex grid, each cell split into 6 positively oriented
// tets around its diagonal.
struct Cube {
  Eigen::MatrixXd V;  // n^3 by 3
  Eigen::MatrixXi T;  // 6 (n-1)^3 by 4
};
inline Cube cube(int n, double scale = 1.0) {
  Cube c;
  c.V.resize(n * n * n, 3);
  auto id = [n](int i, int j, int k) { return i + n * (j + n * k); };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        c.V.row(id(i, j, k)) << scale * i / (n - 1), scale * j / (n - 1), scale * k / (n - 1);
  c.T.resize(6 * (n - 1) * (n - 1) * (n - 1), 4);
  int t = 0;
  for (int k = 0; k + 1 < n; ++k)
    for (int j = 0; j + 1 < n; ++j)
      for (int i = 0; i + 1 < n; ++i) {
        const int v0 = id(i, j, k), v1 = id(i + 1, j, k), v2 = id(i, j + 1, k),
                  v3 = id(i + 1, j + 1, k), v4 = id(i, j, k + 1), v5 = id(i + 1, j, k + 1),
                  v6 = id(i, j + 1, k + 1), v7 = id(i + 1, j + 1, k + 1);
        // Kuhn triangulation: paths from v0 to v7 along the axes.
        c.T.row(t++) << v0, v1, v3, v7;
        c.T.row(t++) << v0, v1, v7, v5;
        c.T.row(t++) << v0, v2, v7, v3;
        c.T.row(t++) << v0, v2, v6, v7;
        c.T.row(t++) << v0, v4, v5, v7;
        c.T.row(t++) << v0, v4, v7, v6;
      }
  // Orient every tet positively: (v1 - v0) x (v2 - v0) . (v3 - v0) > 0.
  for (Eigen::Index e = 0; e < c.T.rows(); ++e) {
    const Eigen::Vector3d a = c.V.row(c.T(e, 0)), b = c.V.row(c.T(e, 1)), d = c.V.row(c.T(e, 2)),
                          f = c.V.row(c.T(e, 3));
    if ((b - a).cross(d - a).dot(f - a) < 0) std::swap(c.T(e, 2), c.T(e, 3));
  }
  return c;
}

// %.17g, so files round-trip exactly.
inline std::string num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// OBJ text of a 2D (z = 0) or 3D vertex list and 0-based faces.
inline std::string obj_text(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::ostringstream s;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    s << "v " << num(V(i, 0)) << " " << num(V(i, 1)) << " " << num(V.cols() > 2 ? V(i, 2) : 0.0)
      << "\n";
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    s << "f " << F(f, 0) + 1 << " " << F(f, 1) + 1 << " " << F(f, 2) + 1 << "\n";
  return s.str();
}

// Medit .mesh text of a tet mesh.
inline std::string medit_text(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  std::ostringstream s;
  s << "MeshVersionFormatted 1\nDimension 3\nVertices\n" << V.rows() << "\n";
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    s << num(V(i, 0)) << " " << num(V(i, 1)) << " " << num(V(i, 2)) << " 0\n";
  s << "Tetrahedra\n" << T.rows() << "\n";
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    s << T(t, 0) + 1 << " " << T(t, 1) + 1 << " " << T(t, 2) + 1 << " " << T(t, 3) + 1 << " 0\n";
  s << "End\n";
  return s.str();
}

// TGF text: joints (3D, z = 0 for 2D rows) then 1-based bones.
inline std::string tgf_text(const Eigen::MatrixXd& C, const Eigen::MatrixXi& BE = {}) {
  std::ostringstream s;
  for (Eigen::Index i = 0; i < C.rows(); ++i)
    s << i + 1 << " " << num(C(i, 0)) << " " << num(C(i, 1)) << " "
      << num(C.cols() > 2 ? C(i, 2) : 0.0) << "\n";
  s << "#\n";
  for (Eigen::Index e = 0; e < BE.rows(); ++e) s << BE(e, 0) + 1 << " " << BE(e, 1) + 1 << "\n";
  s << "#\n";
  return s.str();
}

// A finished run of the command line.
struct CliRun {
  int code = -1;           // exit status (0..255) when it exited
  bool signalled = false;  // killed by a signal (a crash, or the time limit)
  bool timed_out = false;  // exceeded the time limit
  std::string out, err;
  std::string describe() const {
    std::ostringstream s;
    s << "exit " << code << (signalled ? " (signal)" : "") << (timed_out ? " (timed out)" : "")
      << ", stderr: " << err;
    return s.str();
  }
};

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs `bbw args` with stdout / stderr captured under `scratch` (give each concurrent run
// its own), killed after `seconds`. Arguments are passed through the shell: quote paths.
inline CliRun run_cli(const std::string& args, const std::filesystem::path& scratch,
                      int seconds = 60) {
  std::filesystem::create_directories(scratch);
  const auto out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  const std::string cmd = "timeout -s KILL " + std::to_string(seconds) + " " + BBW_CLI + " " +
                          args + " > '" + out.string() + "' 2> '" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CliRun r;
  if (WIFEXITED(status)) {
    const int c = WEXITSTATUS(status);
    // timeout(1) reports a killed child as 128 + signal (137: the time limit's SIGKILL).
    if (c >= 128) {
      r.signalled = true;
      r.timed_out = c == 137;
    }
    r.code = c;
  } else {
    r.signalled = true;
  }
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

inline std::string q(const std::string& path) {
  return "'" + path + "'";
}

// Names of the entries of a directory.
inline std::set<std::string> entries(const std::filesystem::path& dir) {
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    names.insert(e.path().filename().string());
  return names;
}

}  // namespace bbw::robust
