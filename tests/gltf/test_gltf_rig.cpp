// Rigged glTF in, rigged glTF out: the reader (bind pose, parts, joint mapping), the writer
// (only JOINTS_n/WEIGHTS_n change), the procedural character.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/io.hpp"
#include "gltf/gltf_asset.hpp"
#include "gltf_test_util.hpp"

using namespace bbw;
using gltf_test::TempDir;
using nlohmann::ordered_json;

namespace {

// One small character for the whole file (the body at a coarse spacing keeps it fast).
const Character& small_character() {
  static const Character ch = make_character(0.02);
  return ch;
}

int joint_index(const GltfRig& rig, const std::string& name) {
  for (size_t j = 0; j < rig.joints.size(); ++j)
    if (rig.joints[j].name == name) return static_cast<int>(j);
  return -1;
}

// Made-up smooth weights per part (#V by #G), positive, rows summing to 1: enough to check
// what the writer stores.
std::vector<Eigen::MatrixXd> smooth_weights(const GltfRig& rig) {
  std::vector<Eigen::MatrixXd> W;
  const int G = static_cast<int>(rig.group_joint.size());
  for (const GltfPart& p : rig.parts) {
    Eigen::MatrixXd w(p.V.rows(), G);
    for (Eigen::Index v = 0; v < p.V.rows(); ++v) {
      for (int g = 0; g < G; ++g) {
        const double d = (rig.joints[rig.group_joint[g]].head - p.V.row(v).transpose()).norm();
        w(v, g) = 1.0 / (1e-3 + std::pow(d, 4));
      }
      w.row(v) /= w.row(v).sum();
    }
    W.push_back(w);
  }
  return W;
}

// The raw bytes of an accessor's elements (strides removed).
std::string accessor_bytes(const GltfAsset& a, int index) {
  const auto& acc = a.json["accessors"][index];
  if (!acc.contains("bufferView")) return {};
  const auto& bv = a.json["bufferViews"][acc["bufferView"].get<int>()];
  const int ct = acc["componentType"].get<int>();
  const int cb = ct == 5120 || ct == 5121 ? 1 : ct == 5122 || ct == 5123 ? 2 : 4;
  const std::map<std::string, int> nc = {
      {"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}, {"MAT4", 16}};
  const size_t elem = size_t(cb) * nc.at(acc["type"].get<std::string>());
  const size_t stride =
      bv.value("byteStride", size_t(0)) ? bv.value("byteStride", size_t(0)) : elem;
  const size_t start = bv.value("byteOffset", size_t(0)) + acc.value("byteOffset", size_t(0));
  const auto& buf = a.buffers[bv["buffer"].get<int>()];
  std::string out;
  for (int i = 0; i < acc["count"].get<int>(); ++i)
    out.append(reinterpret_cast<const char*>(buf.data() + start + stride * i), elem);
  return out;
}

bool is_skin_attribute(const std::string& s) {
  return s.rfind("JOINTS_", 0) == 0 || s.rfind("WEIGHTS_", 0) == 0;
}

// Every attribute but JOINTS_n/WEIGHTS_n, indices and morph targets: same accessor JSON
// and the same bytes; and everything outside meshes/accessors/bufferViews/buffers equal.
::testing::AssertionResult same_asset_but_influences(const std::string& in_path,
                                                     const std::string& out_path) {
  const GltfAsset a = gltf_detail::load_asset(in_path), b = gltf_detail::load_asset(out_path);
  for (const char* key : {"asset", "scene", "scenes", "nodes", "materials", "textures", "images",
                          "samplers", "skins", "animations", "extensionsUsed", "extras"})
    if (a.json.value(key, ordered_json()) != b.json.value(key, ordered_json()))
      return ::testing::AssertionFailure() << "'" << key << "' differs";
  const auto& ma = a.json["meshes"];
  const auto& mb = b.json["meshes"];
  if (ma.size() != mb.size()) return ::testing::AssertionFailure() << "mesh count differs";
  auto same_accessor = [&](int ia, int ib, const std::string& what) -> std::string {
    if (a.json["accessors"][ia] != b.json["accessors"][ib] &&
        (a.json["accessors"][ia].value("count", -1) != b.json["accessors"][ib].value("count", -2)))
      return what + ": accessor differs";
    if (accessor_bytes(a, ia) != accessor_bytes(b, ib)) return what + ": bytes differ";
    return {};
  };
  int checked = 0;
  for (size_t m = 0; m < ma.size(); ++m) {
    ordered_json ca = ma[m], cb = mb[m];
    for (size_t p = 0; p < ca["primitives"].size(); ++p) {
      auto& pa = ca["primitives"][p];
      auto& pb = cb["primitives"][p];
      for (auto it = pa["attributes"].begin(); it != pa["attributes"].end(); ++it) {
        if (is_skin_attribute(it.key())) continue;
        if (!pb["attributes"].contains(it.key()))
          return ::testing::AssertionFailure() << "mesh " << m << ": " << it.key() << " is gone";
        const std::string e =
            same_accessor(it.value().get<int>(), pb["attributes"][it.key()].get<int>(),
                          "mesh " + std::to_string(m) + " " + it.key());
        if (!e.empty()) return ::testing::AssertionFailure() << e;
        ++checked;
      }
      if (pa.contains("indices")) {
        const std::string e = same_accessor(pa["indices"].get<int>(), pb["indices"].get<int>(),
                                            "mesh " + std::to_string(m) + " indices");
        if (!e.empty()) return ::testing::AssertionFailure() << e;
      }
      for (size_t t = 0; t < pa.value("targets", ordered_json::array()).size(); ++t)
        for (auto it = pa["targets"][t].begin(); it != pa["targets"][t].end(); ++it) {
          const std::string e =
              same_accessor(it.value().get<int>(), pb["targets"][t][it.key()].get<int>(),
                            "mesh " + std::to_string(m) + " target");
          if (!e.empty()) return ::testing::AssertionFailure() << e;
        }
      // Apart from the influences, the primitive's JSON is the same.
      for (auto* prim : {&pa, &pb}) {
        std::vector<std::string> drop;
        for (auto it = (*prim)["attributes"].begin(); it != (*prim)["attributes"].end(); ++it)
          if (is_skin_attribute(it.key())) drop.push_back(it.key());
        for (const auto& d : drop) (*prim)["attributes"].erase(d);
      }
    }
    if (ca != cb)
      return ::testing::AssertionFailure() << "mesh " << m << " differs beyond influences";
  }
  // The images' bytes (in buffer views) too.
  for (size_t i = 0; i < a.json.value("images", ordered_json::array()).size(); ++i) {
    const auto& ia = a.json["images"][i];
    if (!ia.contains("bufferView")) continue;
    auto view_bytes = [](const GltfAsset& x, int v) {
      const auto& bv = x.json["bufferViews"][v];
      const auto& buf = x.buffers[bv["buffer"].get<int>()];
      const size_t o = bv.value("byteOffset", size_t(0));
      return std::string(buf.begin() + o, buf.begin() + o + bv["byteLength"].get<size_t>());
    };
    if (view_bytes(a, ia["bufferView"].get<int>()) !=
        view_bytes(b, b.json["images"][i]["bufferView"].get<int>()))
      return ::testing::AssertionFailure() << "image " << i << " bytes differ";
  }
  return ::testing::AssertionSuccess() << checked << " attributes compared";
}

}  // namespace

TEST(GltfRig, CharacterIsMessyAsPromised) {
  const Character& ch = small_character();
  EXPECT_GE(ch.joint_names.size(), 50u);
  std::set<std::string> names;
  for (const auto& p : ch.parts) names.insert(p.name);
  for (const char* n : {"Body", "Teeth", "Eye_L", "Eye_R", "Hat", "Hair", "Belt"})
    EXPECT_TRUE(names.count(n)) << n;
  // The default character has about 30k vertices in all.
  const Character full = make_character();
  long nv = 0;
  for (const auto& p : full.parts) nv += p.V.rows();
  EXPECT_GT(nv, 20000);
  EXPECT_LT(nv, 40000);
  EXPECT_THROW(make_character(0.001), InvalidInput);
}

TEST(GltfRig, CharacterPassesTheValidator) {
  REQUIRE_GLTF_VALIDATOR();
  TempDir dir;
  write_character_gltf(dir / "c.glb", small_character());
  write_character_gltf(dir / "c.gltf", small_character());
  EXPECT_TRUE(gltf_test::validator_clean(dir / "c.glb"));
  EXPECT_TRUE(gltf_test::validator_clean(dir / "c.gltf"));
}

TEST(GltfRig, ReadsPartsJointsAndTheMapping) {
  TempDir dir;
  write_character_gltf(dir / "c.glb", small_character());
  const GltfRig rig = read_gltf_rig(dir / "c.glb");
  const Character& ch = small_character();
  ASSERT_EQ(rig.joints.size(), ch.joint_names.size());
  // Body, teeth, eyes (two primitives, one vertex set), hat, hair, belt.
  ASSERT_EQ(rig.parts.size(), 6u);
  EXPECT_EQ(rig.parts[2].primitives.size(), 2u);
  EXPECT_EQ(rig.parts[2].V.rows(), ch.parts[2].V.rows() + ch.parts[3].V.rows());
  // Non-indexed hair: one triangle per three vertices.
  EXPECT_EQ(rig.parts[4].F.rows() * 3, rig.parts[4].V.rows());
  // Bind pose: positions as stored, joint heads from the inverse bind matrices.
  EXPECT_LT((rig.parts[0].V - ch.parts[0].V).cwiseAbs().maxCoeff(), 1e-6);
  for (size_t j = 0; j < rig.joints.size(); ++j)
    EXPECT_LT((rig.joints[j].head - ch.joint_heads.row(j).transpose()).norm(), 1e-6);
  // End joints are leaves continuing their parent (whether they are bound is the character
  // path's decision: HeavyGltfRig.RigCommandOnTheCharacter); the fingers' middle joints are
  // segments; the head keeps a segment towards its end joint.
  for (const char* end : {"HeadTop_End", "LeftHandIndex3_End", "RightToe_End"}) {
    const int j = joint_index(rig, end);
    ASSERT_GE(j, 0) << end;
    EXPECT_EQ(rig.joints[j].binding, GltfJoint::Binding::continuation) << end;
    EXPECT_GE(rig.joints[j].group, 0);
  }
  EXPECT_EQ(rig.joints[joint_index(rig, "LeftHandIndex2")].binding, GltfJoint::Binding::segments);
  EXPECT_EQ(rig.joints[joint_index(rig, "Head")].binding, GltfJoint::Binding::segments);
  // Hips: one weight function of three segments (spine, both legs).
  const int hips = joint_index(rig, "Hips");
  const int g = rig.joints[hips].group;
  ASSERT_GE(g, 0);
  EXPECT_EQ((rig.groups.array() == g).count(), 3);
  EXPECT_EQ(rig.groups.size(), rig.handles.num_weights());
  EXPECT_EQ(rig.handles.names.size(), size_t(rig.handles.num_weights()));
  validate_handles(rig.handles, "test");
}

TEST(GltfRig, ExcludedJointsGetNoWeightAndPatternsMustMatch) {
  TempDir dir;
  write_character_gltf(dir / "c.glb", small_character());
  const GltfRig rig = read_gltf_rig(dir / "c.glb", {{"root", "*Thumb?"}});
  for (const char* n : {"root", "LeftHandThumb1", "RightHandThumb2"}) {
    const int j = joint_index(rig, n);
    EXPECT_EQ(rig.joints[j].binding, GltfJoint::Binding::excluded) << n;
    EXPECT_EQ(rig.joints[j].group, -1) << n;
  }
  // Hips is now a root: its segments still go to its children.
  EXPECT_EQ(rig.joints[joint_index(rig, "Hips")].binding, GltfJoint::Binding::segments);
  try {
    read_gltf_rig(dir / "c.glb", {{"Tail*"}});
    FAIL() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("Tail*"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("c.glb"), std::string::npos) << e.what();
  }
}

TEST(GltfRig, WritesOnlyTheInfluences) {
  REQUIRE_GLTF_VALIDATOR();
  TempDir dir;
  write_character_gltf(dir / "c.glb", small_character());
  const GltfRig rig = read_gltf_rig(dir / "c.glb", {{"root"}});
  const std::vector<Eigen::MatrixXd> W = smooth_weights(rig);
  for (const char* out : {"o4.glb", "o8.gltf"}) {
    SCOPED_TRACE(out);
    GltfRigWriteOptions wo;
    wo.influences = std::string(out) == "o4.glb" ? 4 : 8;
    const GltfRigWriteReport rep = write_gltf_rig(dir / out, rig, W, wo);
    EXPECT_EQ(rep.influence_sets, wo.influences / 4);
    EXPECT_TRUE(gltf_test::validator_clean(dir / out));
    EXPECT_TRUE(same_asset_but_influences(dir / "c.glb", dir / out));
    // Read back: the stored influences are W's top k, quantised to sum exactly 65535.
    const GltfRig back = read_gltf_rig(dir / out, {{"root"}});
    ASSERT_EQ(back.parts.size(), rig.parts.size());
    for (size_t p = 0; p < rig.parts.size(); ++p) {
      const GltfPart& bp = back.parts[p];
      ASSERT_EQ(bp.W.cols(), wo.influences);
      for (Eigen::Index v = 0; v < bp.W.rows(); ++v) {
        long sum = 0;
        for (Eigen::Index s = 0; s < bp.W.cols(); ++s) sum += std::lround(bp.W(v, s) * 65535);
        ASSERT_EQ(sum, 65535) << "part " << p << " vertex " << v;
      }
      // The largest influence is the largest weight.
      for (Eigen::Index v = 0; v < bp.W.rows(); v += 97) {
        Eigen::Index best;
        W[p].row(v).maxCoeff(&best);
        Eigen::Index slot;
        bp.W.row(v).maxCoeff(&slot);
        EXPECT_EQ(bp.J(v, slot), rig.group_joint[best]);
      }
    }
  }
  // The .gltf's buffer 0 went to a side file next to it.
  EXPECT_TRUE(std::filesystem::exists(dir / "o8.bin"));
}

TEST(GltfRig, MeshNodeTransformsAreIgnoredAsSkinningDoes) {
  TempDir dir;
  const Eigen::Affine3d M = Eigen::Translation3d(0.3, -0.2, 1.0) *
                            Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()) *
                            Eigen::Scaling(2.0);
  write_character_gltf(dir / "plain.glb", small_character());
  write_character_gltf(dir / "moved.glb", small_character(), M);
  const GltfRig a = read_gltf_rig(dir / "plain.glb"), b = read_gltf_rig(dir / "moved.glb");
  // The bind space is the inverse bind matrices' space: M^-1 of the plain one.
  for (size_t j = 0; j < a.joints.size(); ++j)
    EXPECT_LT((M * b.joints[j].head - a.joints[j].head).norm(), 1e-5);
  double dv = 0;
  for (Eigen::Index v = 0; v < a.parts[0].V.rows(); ++v)
    dv = std::max(
        dv, (M * Eigen::Vector3d(b.parts[0].V.row(v).transpose()) - a.parts[0].V.row(v).transpose())
                .norm());
  EXPECT_LT(dv, 1e-5);
  // The same joints bound the same way.
  for (size_t j = 0; j < a.joints.size(); ++j) EXPECT_EQ(a.joints[j].binding, b.joints[j].binding);
  // In the rest pose, skinning the moved asset puts every vertex where the plain one has it.
  const auto T = gltf_skinning_transforms(b, {});
  const GltfPart& p = b.parts[0];
  for (Eigen::Index v = 0; v < p.V.rows(); v += 37) {
    const int j = p.J(v, 0);
    ASSERT_GE(j, 0);
    EXPECT_LT(
        (T[j] * Eigen::Vector3d(p.V.row(v).transpose()) - a.parts[0].V.row(v).transpose()).norm(),
        1e-5);
  }
}

TEST(GltfRig, PosedSkinningMatchesLinearBlendOfTheStoredWeights) {
  TempDir dir;
  write_character_gltf(dir / "c.glb", small_character());
  const GltfRig rig = read_gltf_rig(dir / "c.glb", {{"root"}});
  write_gltf_rig(dir / "o.glb", rig, smooth_weights(rig));
  const GltfRig back = read_gltf_rig(dir / "o.glb");
  const std::vector<std::pair<int, Eigen::Quaterniond>> rot = {
      {joint_index(back, "LeftArm"),
       Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ()))},
      {joint_index(back, "Head"),
       Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()))}};
  const auto T = gltf_skinning_transforms(back, rot);
  // The left hand's vertices follow the arm's rotation about the shoulder joint.
  const Eigen::Vector3d arm = back.joints[joint_index(back, "LeftArm")].head;
  const Eigen::Vector3d hand = back.joints[joint_index(back, "LeftHand")].head;
  const int jh = joint_index(back, "LeftHand");
  const Eigen::Vector3d expect = arm + rot[0].second * (hand - arm);
  EXPECT_LT((T[jh] * hand - expect).norm(), 1e-6);  // float inverse bind matrices
  // TinyGLTF reads the same first primitive's weights.
  const GltfSkin tiny = read_gltf_skin(dir / "o.glb");
  ASSERT_EQ(tiny.W.rows(), back.parts[0].W.rows());
  EXPECT_LT((tiny.W - back.parts[0].W).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(GltfRig, OurOwnExportComesBackIn) {
  REQUIRE_GLTF_VALIDATOR();
  TempDir dir;
  // A bar of two bones along x, exported by write_gltf_skin.
  Eigen::MatrixXd V(8, 3);
  V << -1, -0.2, -0.2, 1, -0.2, -0.2, 1, 0.2, -0.2, -1, 0.2, -0.2, -1, -0.2, 0.2, 1, -0.2, 0.2, 1,
      0.2, 0.2, -1, 0.2, 0.2;
  Eigen::MatrixXi F(12, 3);
  F << 0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 3, 6, 2, 3, 7, 6, 0, 4, 7, 0, 7, 3, 1,
      2, 6, 1, 6, 5;
  Handles H;
  H.C.resize(3, 3);
  H.C << -0.9, 0, 0, 0, 0, 0, 0.9, 0, 0;
  H.BE.resize(2, 2);
  H.BE << 0, 1, 1, 2;
  H.names = {"upper", "lower"};
  Eigen::MatrixXd W(8, 2);
  for (int v = 0; v < 8; ++v) W.row(v) << (V(v, 0) < 0 ? 1.0 : 0.0), (V(v, 0) < 0 ? 0.0 : 1.0);
  write_gltf_skin(dir / "bar.glb", V, F, W, H);
  const GltfRig rig = read_gltf_rig(dir / "bar.glb");
  ASSERT_EQ(rig.joints.size(), 3u);  // the export's root, then the two bones
  EXPECT_EQ(rig.joints[1].name, "upper");
  EXPECT_EQ(rig.joints[1].binding, GltfJoint::Binding::segments);
  EXPECT_EQ(rig.joints[2].binding, GltfJoint::Binding::continuation);
  const int G = static_cast<int>(rig.group_joint.size());
  Eigen::MatrixXd Wg = Eigen::MatrixXd::Constant(8, G, 1.0 / G);
  write_gltf_rig(dir / "out.glb", rig, {Wg});
  EXPECT_TRUE(gltf_test::validator_clean(dir / "out.glb"));
  EXPECT_TRUE(same_asset_but_influences(dir / "bar.glb", dir / "out.glb"));
  const GltfSkin s = read_gltf_skin(dir / "out.glb");
  EXPECT_EQ(s.V.rows(), 8);
  for (int v = 0; v < 8; ++v) EXPECT_EQ(s.Wq.row(v).sum(), 65535);
}

TEST(GltfRig, BadInputsNameTheFile) {
  TempDir dir;
  // No skin: a plain glTF mesh.
  {
    std::ofstream f(dir / "noskin.gltf");
    f << R"({"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
      "nodes":[{"mesh":0}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
      "min":[0,0,0],"max":[1,1,0]}],"bufferViews":[{"buffer":0,"byteLength":36}],
      "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}]})";
  }
  try {
    read_gltf_rig(dir / "noskin.gltf");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("noskin.gltf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("skin"), std::string::npos) << e.what();
  }
  // An index out of range: the character's .gltf with one index bumped.
  write_character_gltf(dir / "c.gltf", small_character());
  GltfAsset a = gltf_detail::load_asset(dir / "c.gltf");
  const int idx = a.json["meshes"][0]["primitives"][0]["indices"].get<int>();
  const auto& bv = a.json["bufferViews"][a.json["accessors"][idx]["bufferView"].get<int>()];
  std::uint32_t huge = 1u << 30;
  std::memcpy(a.buffers[0].data() + bv["byteOffset"].get<size_t>() + 4 * 5, &huge, 4);
  {
    std::ofstream b(dir / "bad.bin", std::ios::binary);
    b.write(reinterpret_cast<const char*>(a.buffers[0].data()),
            static_cast<std::streamsize>(a.buffers[0].size()));
    ordered_json j = a.json;
    j["buffers"][0]["uri"] = "bad.bin";
    std::ofstream g(dir / "bad.gltf");
    g << j.dump();
  }
  try {
    read_gltf_rig(dir / "bad.gltf");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.gltf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("index 5"), std::string::npos) << e.what();
  }
  // Not a glTF at all; a missing side buffer.
  {
    std::ofstream f(dir / "junk.glb");
    f << "hello";
  }
  EXPECT_THROW(read_gltf_rig(dir / "junk.glb"), ParseError);
  std::filesystem::remove(dir / "bad.bin");
  EXPECT_THROW(read_gltf_rig(dir / "bad.gltf"), ParseError);
  // Writer: wrong sizes.
  const GltfRig rig = read_gltf_rig(dir / "c.gltf");
  EXPECT_THROW(write_gltf_rig(dir / "o.glb", rig, {}), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir / "o.glb"));
}

// The whole command on the character at its default resolution (a coarser body thins the
// gap between palm and fingers until a finger bone leaves the solid): the
// validator's 0/0, only the influences changed, every vertex weighted, the floating hat
// and the eyes moving with the head.
TEST(HeavyGltfRig, RigCommandOnTheCharacter) {
  REQUIRE_GLTF_VALIDATOR();
  TempDir dir;
  write_character_gltf(dir / "c.glb", make_character());
  const gltf_test::Run r =
      gltf_test::run(std::string(BBW_CLI) + " rig " + gltf_test::quote(dir / "c.glb") + " -o " +
                     gltf_test::quote(dir / "out.glb") + " --exclude-joints root --report " +
                     gltf_test::quote(dir / "r.json"));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(gltf_test::validator_clean(dir / "out.glb"));
  EXPECT_TRUE(same_asset_but_influences(dir / "c.glb", dir / "out.glb"));
  const GltfRig back = read_gltf_rig(dir / "out.glb");
  const int head = joint_index(back, "Head"), neck = joint_index(back, "Neck");
  for (const GltfPart& p : back.parts) {
    double head_share = 0.0;
    for (Eigen::Index v = 0; v < p.V.rows(); ++v) {
      double sum = 0.0;
      for (Eigen::Index s = 0; s < p.W.cols(); ++s) {
        sum += p.W(v, s);
        if (p.J(v, s) == head || p.J(v, s) == neck) head_share += p.W(v, s);
      }
      ASSERT_NEAR(sum, 1.0, 1e-9) << p.name << " vertex " << v;
    }
    head_share /= p.V.rows();
    if (p.name.find("'Hat'") != std::string::npos || p.name.find("'Eyes'") != std::string::npos) {
      EXPECT_GT(head_share, 0.9) << p.name;
    }
  }
  std::ifstream f(dir / "r.json");
  const nlohmann::json rep = nlohmann::json::parse(f);
  EXPECT_FALSE(rep["adaptations"].empty());
  // The end joints outside the skin (head top, finger tips, toes) are reported by the
  // character path and get weight 0: no stored influence names them.
  std::string unbound;
  for (const auto& x : rep["adaptations"])
    if (x["kind"] == "unbound_handle") unbound += x["message"].get<std::string>() + "\n";
  for (const char* end : {"HeadTop_End", "LeftHandIndex3_End", "RightToe_End"}) {
    EXPECT_NE(unbound.find(std::string("'") + end + "'"), std::string::npos) << end << unbound;
    const int j = joint_index(back, end);
    for (const GltfPart& p : back.parts)
      for (Eigen::Index v = 0; v < p.V.rows(); ++v)
        for (Eigen::Index s = 0; s < p.W.cols(); ++s) {
          if (p.J(v, s) == j) {
            ASSERT_EQ(p.W(v, s), 0.0) << end << " " << p.name << " " << v;
          }
        }
  }
  EXPECT_EQ(rep["joints"].size(), back.joints.size());
  // The domain per part: the body holds most tets, every count within the domain's.
  ASSERT_EQ(rep["parts"].size(), back.parts.size());
  long body_tets = 0;
  for (const auto& p : rep["parts"]) {
    ASSERT_TRUE(p.contains("domain_tets")) << p.dump();
    EXPECT_LE(p["domain_tets"].get<long>(), rep["elements"].get<long>()) << p.dump();
    EXPECT_LE(p["domain_vertices"].get<long>(), rep["vertices"].get<long>()) << p.dump();
    if (p["name"].get<std::string>().find("'Body' primitive 0") != std::string::npos) {
      body_tets = p["domain_tets"].get<long>();
      EXPECT_GT(p["domain_mean_edge"].get<double>(), 0.0);
    }
  }
  EXPECT_GT(body_tets, rep["elements"].get<long>() / 3);
  // Each weight function's entry is named by its joint (a joint's group, not a segment).
  GltfRigOptions as_run;
  as_run.exclude_joints = {"root"};
  const GltfRig in = read_gltf_rig(dir / "c.glb", as_run);
  ASSERT_EQ(rep["per_handle"].size(), in.group_joint.size());
  for (size_t q = 0; q < in.group_joint.size(); ++q)
    EXPECT_EQ(rep["per_handle"][q]["name"], in.joints[in.group_joint[q]].name) << q;
}
