// The procedural character coarser than its default, as artists ship coarse meshes, on a
// coarse domain: the gap between palm and fingers is thinner than the domain's bulk
// elements. Every finger bone must still be held by the domain along its whole length (the
// size field refines the fingers and the gaps, and the mesher keeps a tet around any bone
// sample a thin part would lose), never an error (before: "bone ... has no point in the
// meshed domain", or bones clipped against the domain). Release only (Heavy): a solve of
// seconds.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "bbw/character.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf_rig.hpp"

namespace fs = std::filesystem;

namespace {

TEST(HeavyCharacterCoarse, FingerBonesThroughAThinGapStayInTheDomain) {
  {
    const double spacing = 0.02;
    const fs::path dir =
        fs::temp_directory_path() / ("bbw-char-coarse-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string glb = (dir / "c.glb").string();
    bbw::write_character_gltf(glb, bbw::make_character(spacing));
    bbw::GltfRigOptions ro;
    ro.exclude_joints = {"root"};
    const bbw::GltfRig rig = bbw::read_gltf_rig(glb, ro);
    fs::remove_all(dir);
    bbw::CharacterOptions co;
    co.groups = rig.groups;
    co.meshing.target_elements = 12000;  // coarse: bulk elements wider than the gaps
    bbw::CharacterWeights cw;
    ASSERT_NO_THROW(cw = bbw::character_weights(rig.surface_parts(), rig.handles, co))
        << "spacing " << spacing;
    ASSERT_TRUE(cw.result.ok()) << cw.result.brief_report();
    for (const Eigen::MatrixXd& W : cw.W) {
      EXPECT_GE(W.minCoeff(), 0.0);
      EXPECT_LE(W.maxCoeff(), 1.0);
      EXPECT_LT((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
    }
    // Every weight function is constrained somewhere (1 at some domain vertex), except the
    // end joints' outside the skin: weight 0, reported as not bound.
    std::string unbound;
    for (const bbw::Adaptation& a : cw.adaptations)
      if (a.kind == "unbound_handle") unbound += a.message + "\n";
    int zero = 0;
    for (Eigen::Index g = 0; g < cw.bc.bc.cols(); ++g) {
      if (cw.bc.bc.col(g).maxCoeff() > 0.999) continue;
      ++zero;
      const std::string& name = rig.joints[rig.group_joint[g]].name;
      EXPECT_NE(unbound.find("'" + name + "'"), std::string::npos) << name << "\n" << unbound;
      for (const Eigen::MatrixXd& W : cw.W) EXPECT_EQ(W.col(g).maxCoeff(), 0.0) << name;
    }
    EXPECT_GT(zero, 0);
    EXPECT_LT(zero, cw.bc.bc.cols() / 2);
    // No bone inside the skin leaves the domain.
    for (const bbw::Adaptation& a : cw.adaptations)
      EXPECT_EQ(a.message.find("outside the meshed domain"), std::string::npos) << a.message;
  }
}

}  // namespace
