// The character path at any domain size: --elements from 2,000 to 200,000 binds the
// procedural character and the shared arm without an error, every bone held by the domain
// (no piece of one outside it) and every weight function at 1 somewhere. A coarser domain
// is a rougher answer, never a refusal (before: "bone ... has no point in the meshed
// domain" and "every vertex it claims is shared with another handle" at coarse sizes).
// The procedural character's coarse end runs in every build; the arm and the fine end,
// solves of tens of seconds, only in the heavy set.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <iostream>
#include <string>

#include "bbw/character.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/io.hpp"

namespace fs = std::filesystem;

namespace {

struct Rig {
  std::vector<bbw::SurfacePart> parts;
  bbw::Handles H;
  Eigen::VectorXi groups;
};

Rig procedural_character() {
  const fs::path dir = fs::temp_directory_path() / ("bbw-char-sweep-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string glb = (dir / "c.glb").string();
  bbw::write_character_gltf(glb, bbw::make_character());
  bbw::GltfRigOptions ro;
  ro.exclude_joints = {"root"};
  const bbw::GltfRig rig = bbw::read_gltf_rig(glb, ro);
  fs::remove_all(dir);
  return {rig.surface_parts(), rig.handles, rig.groups};
}

Rig shared_arm() {
  const std::string d = std::string(BBW_SHARED_DATA) + "/rigs/";
  const bbw::TriMesh m = bbw::read_triangle_mesh(d + "arm.obj");
  return {{{"arm", m.V, m.F}}, bbw::read_handles(d + "arm.tgf"), {}};
}

void expect_binds(const Rig& rig, int elements, const std::string& what) {
  bbw::CharacterOptions co;
  co.groups = rig.groups;
  co.bridge_distance = bbw::CharacterOptions::kBridgeDefault;
  co.meshing.target_elements = elements;
  bbw::CharacterWeights cw;
  ASSERT_NO_THROW(cw = bbw::character_weights(rig.parts, rig.H, co)) << what << " " << elements;
  // Bound: certified to the asked accuracy, or (the fine end, where a handle can stop at
  // the iteration limit) within 1/255, which every front end writes with a warning.
  ASSERT_TRUE(cw.result.usable()) << what << " " << elements << ": " << cw.result.brief_report();
  if (!cw.result.ok())
    std::cout << what << " " << elements
              << ": written with a warning: " << cw.result.shortfall(1e-5, 0.0) << "\n";
  for (const Eigen::MatrixXd& W : cw.W) {
    EXPECT_GE(W.minCoeff(), 0.0);
    EXPECT_LE(W.maxCoeff(), 1.0);
    EXPECT_LT((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
  }
  // Every weight function is 1 somewhere, but those the path reports as not bound (end
  // joints outside the skin), which are 0 everywhere.
  long unbound = 0;
  for (const bbw::Adaptation& a : cw.adaptations) unbound += a.kind == "unbound_handle";
  long zero = 0;
  for (Eigen::Index g = 0; g < cw.bc.bc.cols(); ++g) {
    if (cw.bc.bc.col(g).maxCoeff() > 0.999) continue;
    ++zero;
    for (const Eigen::MatrixXd& W : cw.W) EXPECT_EQ(W.col(g).maxCoeff(), 0.0) << what;
  }
  EXPECT_LE(zero, unbound) << what << " " << elements;
  for (const bbw::Adaptation& a : cw.adaptations)
    EXPECT_EQ(a.message.find("outside the meshed domain"), std::string::npos)
        << what << " " << elements << ": " << a.message;
  // The count follows the request (loosely: sizes are powers of two apart, and the coarse
  // end is set by the parts themselves).
  const double tets = static_cast<double>(cw.domain.domain.T.rows());
  EXPECT_GT(tets, 0.1 * elements) << what;
  EXPECT_LT(tets, 4.0 * elements) << what;
}

TEST(CharacterSweep, ProceduralCharacterBindsOnCoarseDomains) {
  const Rig rig = procedural_character();
  for (int n : {2000, 6000}) expect_binds(rig, n, "character");
}

TEST(HeavyCharacterSweep, ArmAndCharacterBindFrom2000To200000Elements) {
  const Rig character = procedural_character();
  for (int n : {20000, 200000}) expect_binds(character, n, "character");
  if (!fs::exists(std::string(BBW_SHARED_DATA) + "/rigs/arm.obj"))
    GTEST_SKIP() << "the arm: no shared data at " << BBW_SHARED_DATA << " (the character passed)";
  const Rig arm = shared_arm();
  for (int n : {2000, 20000, 200000}) expect_binds(arm, n, "arm");
}

}  // namespace
