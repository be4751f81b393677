// BVH motion files and their mapping onto a rig's bones.
#include <cmath>
#include <string>

#include "bbw/error.hpp"
#include "bbw/pose.hpp"
#include "io/io_util.hpp"

namespace bbw {

namespace {

enum Channel { Xpos, Ypos, Zpos, Xrot, Yrot, Zrot };

class BvhParser {
 public:
  BvhParser(const std::string& path, const std::string& text) : path_(path), cur_(text, '\0') {}

  Motion parse() {
    expect("HIERARCHY");
    std::string_view tok;
    if (!cur_.next(tok) || tok != "ROOT") fail("expected ROOT");
    joint(-1);
    expect("MOTION");
    expect("Frames:");
    const long long frames = integer();
    if (frames < 0) fail("negative frame count");
    expect("Frame");
    expect("Time:");
    M_.frame_time = real();
    const int nj = static_cast<int>(M_.joints.size());
    M_.offsets.resize(nj, 3);
    for (int j = 0; j < nj; ++j) M_.offsets.row(j) = offsets_[j].transpose();
    int channels = 0;
    for (const auto& c : channels_) channels += static_cast<int>(c.size());
    // Bound the allocation by the bytes left: each value takes at least 2 bytes.
    if (channels > 0 &&
        static_cast<unsigned long long>(frames) * channels > cur_.remaining_bytes() / 2 + 1)
      fail("the file is too short for " + std::to_string(frames) + " frames");
    M_.rotations.assign(frames, std::vector<Eigen::Quaterniond>(nj));
    M_.translations.assign(frames, std::vector<Eigen::Vector3d>(nj, Eigen::Vector3d::Zero()));
    for (long long f = 0; f < frames; ++f)
      for (int j = 0; j < nj; ++j) {
        Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
        for (Channel c : channels_[j]) {
          const double x = real();
          if (c <= Zpos) {
            M_.translations[f][j](c) = x;
          } else {
            const Eigen::Vector3d axis = Eigen::Vector3d::Unit(c - Xrot);
            q = q * Eigen::Quaterniond(Eigen::AngleAxisd(x * M_PI / 180.0, axis));
          }
        }
        M_.rotations[f][j] = q;
      }
    if (cur_.next(tok)) fail("unexpected " + io::quote(tok) + " after the last frame");
    return M_;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw ParseError(path_, cur_.line(), why);
  }
  void expect(std::string_view word) {
    std::string_view tok;
    if (!cur_.next(tok)) fail("expected " + std::string(word) + ", got the end of the file");
    if (tok != word) fail("expected " + std::string(word) + ", got " + io::quote(tok));
  }
  double real() {
    std::string_view tok;
    if (!cur_.next(tok)) fail("expected a number, got the end of the file");
    double x;
    if (io::parse_double(tok, x) != io::NumberStatus::ok)
      fail("expected a number, got " + io::quote(tok));
    return x;
  }
  long long integer() {
    std::string_view tok;
    if (!cur_.next(tok)) fail("expected an integer, got the end of the file");
    long long x;
    if (io::parse_int(tok, x) != io::NumberStatus::ok)
      fail("expected an integer, got " + io::quote(tok));
    return x;
  }
  Eigen::Vector3d offset() {
    expect("OFFSET");
    Eigen::Vector3d o;
    for (int c = 0; c < 3; ++c) o(c) = real();
    return o;
  }

  // After ROOT/JOINT: name { OFFSET CHANNELS (JOINT | End Site)* }
  void joint(int parent) {
    if (++depth_ > 1000) fail("hierarchy nested too deeply");
    std::string_view tok;
    if (!cur_.next(tok)) fail("expected a joint name");
    const std::string name(tok);
    if (name == "{") fail("missing joint name");
    for (const std::string& other : M_.joints)
      if (other == name) fail("joint name " + io::quote(name) + " used twice");
    const int me = static_cast<int>(M_.joints.size());
    M_.joints.push_back(name);
    M_.parent.push_back(parent);
    offsets_.emplace_back();
    channels_.emplace_back();
    expect("{");
    offsets_[me] = offset();
    expect("CHANNELS");
    const long long n = integer();
    if (n < 0 || n > 6) fail("expected 0 to 6 channels, got " + std::to_string(n));
    bool used[6] = {};
    for (long long c = 0; c < n; ++c) {
      if (!cur_.next(tok)) fail("expected a channel name");
      static const char* names[] = {"Xposition", "Yposition", "Zposition",
                                    "Xrotation", "Yrotation", "Zrotation"};
      int k = -1;
      for (int i = 0; i < 6; ++i)
        if (tok == names[i]) k = i;
      if (k < 0) fail("unknown channel " + io::quote(tok));
      if (used[k]) fail("channel " + io::quote(tok) + " repeated");
      used[k] = true;
      channels_[me].push_back(static_cast<Channel>(k));
    }
    for (;;) {
      if (!cur_.next(tok)) fail("unexpected end of the file in joint " + io::quote(name));
      if (tok == "}") break;
      if (tok == "JOINT") {
        joint(me);
      } else if (tok == "End") {
        expect("Site");
        expect("{");
        offset();
        expect("}");
      } else {
        fail("expected JOINT, End Site or }, got " + io::quote(tok));
      }
    }
    --depth_;
  }

  const std::string& path_;
  io::TokenCursor cur_;
  Motion M_;
  std::vector<Eigen::Vector3d> offsets_;
  std::vector<std::vector<Channel>> channels_;
  int depth_ = 0;
};

void check_frame(const Motion& M, int f) {
  if (f < 0 || f >= M.num_frames())
    throw InvalidInput("motion: frame " + std::to_string(f) + " out of range [0, " +
                       std::to_string(M.num_frames()) + ")");
}

// Global rotations and positions of every joint in frame f (f = -1: the zero-channel pose).
void globals(const Motion& M, int f, std::vector<Eigen::Quaterniond>& G,
             std::vector<Eigen::Vector3d>& p) {
  const size_t nj = M.joints.size();
  G.assign(nj, Eigen::Quaterniond::Identity());
  p.assign(nj, Eigen::Vector3d::Zero());
  for (size_t j = 0; j < nj; ++j) {  // parents precede children in file order
    const Eigen::Vector3d local =
        M.offsets.row(j).transpose() + (f >= 0 ? M.translations[f][j] : Eigen::Vector3d::Zero());
    const Eigen::Quaterniond R = f >= 0 ? M.rotations[f][j] : Eigen::Quaterniond::Identity();
    const int q = M.parent[j];
    if (q < 0) {
      G[j] = R;
      p[j] = local;
    } else {
      G[j] = G[q] * R;
      p[j] = p[q] + G[q] * local;
    }
  }
}

// The BVH joint of each bone, by name.
std::vector<int> bone_joints(const Handles& H, const Motion& M) {
  const int np = static_cast<int>(H.P.size());
  const int m = static_cast<int>(H.BE.rows());
  std::vector<int> J(m, -1);
  for (int b = 0; b < m; ++b) {
    const std::string name =
        static_cast<int>(H.names.size()) > np + b ? H.names[np + b] : std::string();
    if (name.empty())
      throw InvalidInput("motion: " + H.describe(np + b) +
                         " has no name to match a BVH joint (name the bones in a JSON rig)");
    for (size_t j = 0; j < M.joints.size(); ++j)
      if (M.joints[j] == name) J[b] = static_cast<int>(j);
    if (J[b] < 0)
      throw InvalidInput("motion: " + H.describe(np + b) + " matches no BVH joint named '" + name +
                         "'");
  }
  return J;
}

}  // namespace

Motion read_bvh(const std::string& path) {
  const std::string text = io::read_file(path);
  return BvhParser(path, text).parse();
}

std::vector<Eigen::Quaterniond> motion_frame_rotations(const Handles& H, const Motion& M, int f) {
  check_frame(M, f);
  const std::vector<int> J = bone_joints(H, M);
  std::vector<Eigen::Quaterniond> G;
  std::vector<Eigen::Vector3d> p;
  globals(M, f, G, p);
  const Eigen::VectorXi parent = bone_parents(H);
  std::vector<Eigen::Quaterniond> dQ(J.size());
  for (size_t b = 0; b < J.size(); ++b) {
    const int q = parent(b);
    dQ[b] = q < 0 ? G[J[b]] : G[J[q]].conjugate() * G[J[b]];
  }
  return dQ;
}

Pose motion_frame_pose(const Handles& H, const Motion& M, int f) {
  const std::vector<Eigen::Quaterniond> dQ = motion_frame_rotations(H, M, f);
  const std::vector<int> J = bone_joints(H, M);
  std::vector<Eigen::Quaterniond> G, G0;
  std::vector<Eigen::Vector3d> p, p0;
  globals(M, f, G, p);
  globals(M, -1, G0, p0);
  const Eigen::VectorXi parent = bone_parents(H);
  std::vector<Eigen::Vector3d> dT(J.size(), Eigen::Vector3d::Zero());
  for (size_t b = 0; b < J.size(); ++b)
    if (parent(b) < 0) dT[b] = p[J[b]] - p0[J[b]];
  return forward_kinematics(H, dQ, dT);
}

}  // namespace bbw
