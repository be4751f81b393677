// read_gltf_bone_motion: an animation written by write_gltf_skin comes back as the bones'
// relative rotations it was written from; bad requests name the file and the bone.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/gltf_motion.hpp"
#include "gltf/gltf_test_util.hpp"

namespace {

using gltf_test::TempDir;

// A strip along x with a point handle and a chain of two bones on it (weights: tip, a, b).
struct Strip {
  Eigen::MatrixXd V, W;
  Eigen::MatrixXi F;
  bbw::Handles H;
};
Strip strip() {
  Strip s;
  const int n = 7;
  s.V.resize(2 * n, 3);
  s.W = Eigen::MatrixXd::Zero(2 * n, 3);
  for (int k = 0; k < n; ++k) {
    const double x = k * 0.5;
    s.V.row(2 * k) << x, -0.2, 0.0;
    s.V.row(2 * k + 1) << x, 0.2, 0.0;
    const double u = double(k) / (n - 1);
    for (int r = 0; r < 2; ++r) s.W.row(2 * k + r) << 0.2 * (1 - u), 0.8 * (1 - u), u;
  }
  s.F.resize(2 * (n - 1), 3);
  for (int k = 0; k + 1 < n; ++k) {
    s.F.row(2 * k) << 2 * k, 2 * k + 2, 2 * k + 1;
    s.F.row(2 * k + 1) << 2 * k + 1, 2 * k + 2, 2 * k + 3;
  }
  s.H.C.resize(4, 3);
  s.H.C << -0.5, 0, 0, 0, 0, 0, 1.5, 0, 0, 3, 0, 0;
  s.H.P.resize(1);
  s.H.P << 0;
  s.H.BE.resize(2, 2);
  s.H.BE << 1, 2, 2, 3;
  s.H.names = {"tip", "a", "b"};
  return s;
}

Eigen::Quaterniond about(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()));
}

double angle_between(const Eigen::Quaterniond& p, const Eigen::Quaterniond& q) {
  return p.angularDistance(q);
}

TEST(GltfMotion, ReadsBackTheRotationsItWasWrittenFrom) {
  TempDir dir;
  const Strip s = strip();
  bbw::GltfExportOptions opt;
  bbw::GltfAnimation an;
  an.name = "wave";
  an.times = {0.0, 0.5, 1.25};
  an.rotations = {{Eigen::Quaterniond::Identity(), Eigen::Quaterniond::Identity()},
                  {about(20, {0, 0, 1}), about(-35, {0, 0, 1})},
                  {about(40, {0, 1, 1}), about(70, {1, 0, 0})}};
  opt.animations = {an};
  for (const char* name : {"rig.glb", "rig.gltf"}) {
    bbw::write_gltf_skin(dir / name, s.V, s.F, s.W, s.H, opt);
    const bbw::BoneMotion m = bbw::read_gltf_bone_motion(dir / name, s.H);
    ASSERT_EQ(m.times.size(), 3u) << name;
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(m.times[k], an.times[k], 1e-6);
      ASSERT_EQ(m.rotations[k].size(), 2u);
      for (std::size_t i = 0; i < 2; ++i)
        EXPECT_LT(angle_between(m.rotations[k][i], an.rotations[k][i]), 1e-5)
            << name << " key " << k << " bone " << i;
    }
  }
}

TEST(GltfMotion, ErrorsNameTheFileAndTheBone) {
  TempDir dir;
  const Strip s = strip();
  bbw::write_gltf_skin(dir / "still.glb", s.V, s.F, s.W, s.H);  // no animation
  try {
    (void)bbw::read_gltf_bone_motion(dir / "still.glb", s.H);
    ADD_FAILURE() << "no throw";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("still.glb: no animation 0"), std::string::npos)
        << e.what();
  }
  bbw::GltfExportOptions opt;
  opt.animations = {{"a", {0.0}, {{about(10, {0, 0, 1}), about(10, {0, 0, 1})}}}};
  bbw::write_gltf_skin(dir / "moving.glb", s.V, s.F, s.W, s.H, opt);
  bbw::Handles other = s.H;
  other.names[2] = "forearm";
  try {
    (void)bbw::read_gltf_bone_motion(dir / "moving.glb", other);
    ADD_FAILURE() << "no throw";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("forearm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("moving.glb"), std::string::npos) << e.what();
  }
}

}  // namespace
