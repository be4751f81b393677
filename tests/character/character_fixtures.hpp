// Procedural parts for the character tests: ellipsoids (a body, an arm), spheres (eyes,
// accessories), with outward faces unless flipped on purpose.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <string>

#include "bbw/character.hpp"

namespace bbw::testchar {

// An ellipsoid with centre c and radii r: nlat rings of nlon vertices and two poles,
// faces oriented outward.
inline SurfacePart ellipsoid(const std::string& name, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& r, int nlat = 12, int nlon = 24) {
  SurfacePart p;
  p.name = name;
  const int nv = nlat * nlon + 2;
  p.V.resize(nv, 3);
  p.V.row(0) = (c + Eigen::Vector3d(r(0), 0, 0)).transpose();  // poles on the x axis
  p.V.row(nv - 1) = (c - Eigen::Vector3d(r(0), 0, 0)).transpose();
  for (int i = 0; i < nlat; ++i) {
    const double th = std::numbers::pi * (i + 1) / (nlat + 1);
    for (int j = 0; j < nlon; ++j) {
      const double ph = 2.0 * std::numbers::pi * j / nlon;
      p.V.row(1 + i * nlon + j) << c(0) + r(0) * std::cos(th),
          c(1) + r(1) * std::sin(th) * std::cos(ph), c(2) + r(2) * std::sin(th) * std::sin(ph);
    }
  }
  p.F.resize(2 * nlon * nlat, 3);
  int f = 0;
  auto at = [&](int i, int j) { return 1 + i * nlon + (j % nlon); };
  for (int j = 0; j < nlon; ++j) {
    p.F.row(f++) << 0, at(0, j), at(0, j + 1);
    p.F.row(f++) << nv - 1, at(nlat - 1, j + 1), at(nlat - 1, j);
  }
  for (int i = 0; i + 1 < nlat; ++i)
    for (int j = 0; j < nlon; ++j) {
      p.F.row(f++) << at(i, j), at(i + 1, j), at(i + 1, j + 1);
      p.F.row(f++) << at(i, j), at(i + 1, j + 1), at(i, j + 1);
    }
  // Outward: the shape is convex, so each face's normal points away from the centre.
  for (int k = 0; k < p.F.rows(); ++k) {
    const Eigen::Vector3d a = p.V.row(p.F(k, 0)), b = p.V.row(p.F(k, 1)), d = p.V.row(p.F(k, 2));
    if ((b - a).cross(d - a).dot((a + b + d) / 3.0 - c) < 0.0)
      p.F.row(k) = Eigen::RowVector3i(p.F(k, 0), p.F(k, 2), p.F(k, 1));
  }
  return p;
}

inline SurfacePart sphere(const std::string& name, const Eigen::Vector3d& c, double r) {
  return ellipsoid(name, c, Eigen::Vector3d::Constant(r), 8, 16);
}

inline SurfacePart flipped(SurfacePart p) {
  p.F.col(1).swap(p.F.col(2));
  return p;
}

// A body along x (radii 1.3, 0.35, 0.35) with two bones: "torso" (-1, 0, 0) -> (0.3, 0, 0)
// and "head" (0.3, 0, 0) -> (1.1, 0, 0).
inline SurfacePart body() {
  return ellipsoid("body", Eigen::Vector3d::Zero(), Eigen::Vector3d(1.3, 0.35, 0.35));
}
inline Handles two_bones(double end_x = 1.1) {
  Handles H;
  H.C.resize(3, 3);
  H.C << -1.0, 0, 0, 0.3, 0, 0, end_x, 0, 0;
  H.BE.resize(2, 2);
  H.BE << 0, 1, 1, 2;
  H.names = {"torso", "head"};
  return H;
}

inline double signed_volume(const SurfacePart& p) {
  double v = 0.0;
  for (int k = 0; k < p.F.rows(); ++k) {
    const Eigen::Vector3d a = p.V.row(p.F(k, 0)), b = p.V.row(p.F(k, 1)), d = p.V.row(p.F(k, 2));
    v += a.dot(b.cross(d)) / 6.0;
  }
  return v;
}

}  // namespace bbw::testchar
