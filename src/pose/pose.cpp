// Forward kinematics, relative-rotation files, pose files and pseudo-edge rotations.
#include "bbw/pose.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/json_util.hpp"

namespace bbw {

namespace {

Eigen::Vector3d joint3(const Handles& H, int c) {
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  r.head(H.dim()) = H.C.row(c).transpose();
  return r;
}

}  // namespace

Eigen::VectorXi bone_parents(const Handles& H) {
  const int m = static_cast<int>(H.BE.rows());
  Eigen::VectorXi P = Eigen::VectorXi::Constant(m, -1);
  for (int i = 0; i < m; ++i)
    for (int p = 0; p < m; ++p)
      if (p != i && H.BE(p, 1) == H.BE(i, 0)) {
        P(i) = p;
        break;
      }
  return P;
}

Pose forward_kinematics(const Handles& H, const std::vector<Eigen::Quaterniond>& dQ) {
  return forward_kinematics(H, dQ, {});
}

Pose forward_kinematics(const Handles& H, const std::vector<Eigen::Quaterniond>& dQ,
                        const std::vector<Eigen::Vector3d>& dT) {
  const int m = static_cast<int>(H.BE.rows());
  const int np = static_cast<int>(H.P.size());
  if (static_cast<int>(dQ.size()) != m)
    throw InvalidInput("forward kinematics: " + std::to_string(dQ.size()) + " rotations for " +
                       std::to_string(m) + " bones");
  if (!dT.empty() && static_cast<int>(dT.size()) != m)
    throw InvalidInput("forward kinematics: " + std::to_string(dT.size()) + " translations for " +
                       std::to_string(m) + " bones");
  const Eigen::VectorXi parent = bone_parents(H);
  std::vector<Eigen::Quaterniond> vQ(m);
  std::vector<Eigen::Vector3d> vT(m);
  std::vector<int> state(m, 0);  // 0 todo, 1 in progress, 2 done
  auto translation = [&](int b) {
    Eigen::Vector3d t = dT.empty() ? Eigen::Vector3d::Zero() : dT[b];
    if (H.dim() == 2) t.z() = 0.0;
    return t;
  };
  std::function<void(int)> fk = [&](int b) {
    if (state[b] == 2) return;
    if (state[b] == 1)
      throw InvalidInput("forward kinematics: bones form a cycle through " + H.describe(np + b));
    state[b] = 1;
    const Eigen::Vector3d r = joint3(H, H.BE(b, 0));
    const int p = parent(b);
    if (p < 0) {
      vQ[b] = dQ[b];
      vT[b] = r - dQ[b] * r + translation(b);
    } else {
      fk(p);
      vQ[b] = vQ[p] * dQ[b];
      vT[b] = vT[p] - vQ[b] * r + vQ[p] * (r + translation(b));
    }
    state[b] = 2;
  };
  for (int b = 0; b < m; ++b) fk(b);
  Pose T(np + m, Eigen::Affine3d::Identity());
  for (int b = 0; b < m; ++b) {
    Eigen::Affine3d A = Eigen::Affine3d::Identity();
    A.linear() = vQ[b].toRotationMatrix();
    A.translation() = vT[b];
    T[np + b] = A;
  }
  return T;
}

std::vector<Eigen::Quaterniond> read_bone_rotations(const std::string& path, const Handles& H) {
  const Eigen::MatrixXd Q = read_dmat(path);
  const Eigen::Index m = H.BE.rows();
  Eigen::MatrixXd R;  // m by 4
  if (Q.cols() == 1 && Q.rows() == 4 * m) {
    R.resize(m, 4);
    for (Eigen::Index b = 0; b < m; ++b) R.row(b) = Q.block(4 * b, 0, 4, 1).transpose();
  } else if (Q.rows() == m && Q.cols() == 4) {
    R = Q;
  } else {
    throw ParseError(path, 0,
                     "expected " + std::to_string(4 * m) +
                         " values (a quaternion x y z w per "
                         "bone, " +
                         std::to_string(m) + " bones), got a " + std::to_string(Q.rows()) + " by " +
                         std::to_string(Q.cols()) + " matrix");
  }
  std::vector<Eigen::Quaterniond> dQ(m);
  for (Eigen::Index b = 0; b < m; ++b) {
    dQ[b] = Eigen::Quaterniond(R(b, 3), R(b, 0), R(b, 1), R(b, 2));
    if (!(std::abs(dQ[b].norm() - 1.0) <= 1e-6))
      throw ParseError(path, 0,
                       "the rotation of bone " + std::to_string(b) +
                           " is not a unit quaternion (norm " + std::to_string(dQ[b].norm()) + ")");
  }
  return dQ;
}

// ---------------------------------------------------------------------------------------

Pose pseudo_edge_rotations(const Handles& H, const Pose& T, const std::vector<bool>& enabled) {
  const int np = static_cast<int>(H.P.size());
  const int dim = H.dim();
  if (static_cast<int>(T.size()) < H.num_weights())
    throw InvalidInput("pseudo-edge rotations: " + std::to_string(T.size()) + " transforms for " +
                       std::to_string(H.num_weights()) + " handles");
  if (!enabled.empty() && static_cast<int>(enabled.size()) != np)
    throw InvalidInput("pseudo-edge rotations: " + std::to_string(enabled.size()) + " flags for " +
                       std::to_string(np) + " point handles");
  // Map from C index to point-handle index.
  std::vector<int> point_of(H.C.rows(), -1);
  for (int j = 0; j < np; ++j) point_of[H.P(j)] = j;
  std::vector<std::vector<int>> nbr(np);
  for (Eigen::Index e = 0; e < H.PE.rows(); ++e) {
    const int a = point_of[H.PE(e, 0)], b = point_of[H.PE(e, 1)];
    if (a < 0 || b < 0)
      throw InvalidInput("pseudo-edge " + std::to_string(e) + " does not join two point handles");
    nbr[a].push_back(b);
    nbr[b].push_back(a);
  }
  std::vector<Eigen::Vector3d> c(np), cp(np);
  for (int j = 0; j < np; ++j) {
    c[j] = joint3(H, H.P(j));
    cp[j] = T[j] * c[j];
    if (dim == 2) cp[j].z() = 0.0;
  }
  Pose out = T;
  for (int j = 0; j < np; ++j) {
    if (!enabled.empty() && !enabled[j]) continue;
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();  // sum a b^T
    Eigen::Vector3d amean = Eigen::Vector3d::Zero(), bmean = Eigen::Vector3d::Zero();
    int used = 0;
    for (int k : nbr[j]) {
      const Eigen::Vector3d a = c[k] - c[j], b = cp[k] - cp[j];
      if (a.squaredNorm() == 0.0 || b.squaredNorm() == 0.0) continue;
      S += a * b.transpose();
      // Orient collinear vectors alike before averaging (a and -a span the same line).
      const double sgn = amean.dot(a) < 0.0 ? -1.0 : 1.0;
      amean += sgn * a;
      bmean += sgn * b;
      ++used;
    }
    if (used == 0) continue;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (dim == 2) {
      // Closed form in the plane: the angle maximising sum a . R b.
      const double s = S(0, 1) - S(1, 0), cth = S(0, 0) + S(1, 1);
      const double th = std::atan2(s, cth);
      R.topLeftCorner<2, 2>() << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
    } else {
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::Vector3d sv = svd.singularValues();
      if (sv(1) <= 1e-12 * sv(0)) {
        // Rank one: only a direction is known; the minimal rotation taking a onto b.
        const Eigen::Vector3d a = amean.normalized(), b = bmean.normalized();
        const double d = a.dot(b);
        if (d < -1.0 + 1e-15) {
          Eigen::Vector3d axis = a.cross(Eigen::Vector3d::UnitX());
          if (axis.norm() < 1e-6) axis = a.cross(Eigen::Vector3d::UnitY());
          R = Eigen::AngleAxisd(M_PI, axis.normalized()).toRotationMatrix();
        } else {
          R = Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
        }
      } else {
        const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
        Eigen::Vector3d dg(1.0, 1.0, (V * U.transpose()).determinant() < 0.0 ? -1.0 : 1.0);
        R = V * dg.asDiagonal() * U.transpose();
      }
    }
    Eigen::Affine3d A = Eigen::Affine3d::Identity();
    A.linear() = R;
    A.translation() = cp[j] - R * c[j];
    out[j] = A;
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Pose files.

namespace {

using nlohmann::json;

class PoseReader {
 public:
  PoseReader(const std::string& path, const Handles& H) : path_(path), H_(H) {}

  Pose read(const json& root) {
    if (!root.is_object()) fail("", "expected a JSON object");
    for (auto it = root.begin(); it != root.end(); ++it)
      if (it.key() != "handles" && it.key() != "skeleton" && it.key() != "auto_rotate" &&
          it.key() != "comment" && it.key() != "$schema")
        fail(it.key(), "unknown key");
    bool relative = false;
    if (root.contains("skeleton")) {
      const json& s = root["skeleton"];
      if (s == "relative")
        relative = true;
      else if (s != "absolute")
        fail("skeleton", "expected \"absolute\" or \"relative\"");
    }
    const int np = static_cast<int>(H_.P.size());
    const int m = static_cast<int>(H_.BE.rows());
    const int nw = H_.num_weights();
    Pose T(nw, Eigen::Affine3d::Identity());
    std::vector<Eigen::Quaterniond> dQ(m, Eigen::Quaterniond::Identity());
    std::vector<Eigen::Vector3d> dT(m, Eigen::Vector3d::Zero());
    std::vector<bool> seen(nw, false), has_rotation(nw, false);
    if (root.contains("handles")) {
      const json& hs = root["handles"];
      if (!hs.is_array()) fail("handles", "expected an array");
      for (size_t e = 0; e < hs.size(); ++e) {
        const std::string where = "handles[" + std::to_string(e) + "]";
        const json& h = hs[e];
        if (!h.is_object()) fail(where, "expected an object");
        for (auto it = h.begin(); it != h.end(); ++it) {
          static const char* keys[] = {"handle", "translate", "rotate", "scale",
                                       "pivot",  "matrix",    "comment"};
          if (std::find_if(std::begin(keys), std::end(keys),
                           [&](const char* k) { return it.key() == k; }) == std::end(keys))
            fail(where + "." + it.key(), "unknown key");
        }
        if (!h.contains("handle")) fail(where, "missing \"handle\" (a name or an index)");
        const int j = handle_index(h["handle"], where + ".handle");
        if (seen[j]) fail(where + ".handle", H_.describe(j) + " is posed twice");
        seen[j] = true;
        const bool bone = j >= np;
        has_rotation[j] = h.contains("rotate") || h.contains("matrix");
        if (relative && bone) {
          if (h.contains("scale") || h.contains("matrix") || h.contains("pivot"))
            fail(where, "with \"skeleton\": \"relative\" a bone takes only rotate and translate");
          if (h.contains("rotate")) dQ[j - np] = rotation(h["rotate"], where + ".rotate");
          if (h.contains("translate")) dT[j - np] = vec(h["translate"], where + ".translate");
          continue;
        }
        T[j] = transform(h, j, where);
      }
    }
    if (relative && m > 0) {
      const Pose fk = forward_kinematics(H_, dQ, dT);
      for (int b = 0; b < m; ++b) T[np + b] = fk[np + b];
    }
    if (root.contains("auto_rotate")) {
      const json& a = root["auto_rotate"];
      std::vector<bool> on(np, false);
      if (a.is_boolean()) {
        if (a.get<bool>())
          for (int j = 0; j < np; ++j) on[j] = !has_rotation[j];
      } else if (a.is_array()) {
        for (size_t e = 0; e < a.size(); ++e) {
          const std::string where = "auto_rotate[" + std::to_string(e) + "]";
          const int j = handle_index(a[e], where);
          if (j >= np) fail(where, H_.describe(j) + " is not a point handle");
          if (has_rotation[j]) fail(where, H_.describe(j) + " also has an explicit rotation");
          on[j] = true;
        }
      } else {
        fail("auto_rotate", "expected true, false or an array of point handles");
      }
      T = pseudo_edge_rotations(H_, T, on);
    }
    return T;
  }

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& why) const {
    throw ParseError(path_, 0, where.empty() ? why : where + ": " + why);
  }

  int handle_index(const json& v, const std::string& where) const {
    const int nw = H_.num_weights();
    if (v.is_number_integer()) {
      const long long j = v.get<long long>();
      if (j < 0 || j >= nw)
        fail(where,
             "handle index " + std::to_string(j) + " out of range [0, " + std::to_string(nw) + ")");
      return static_cast<int>(j);
    }
    if (!v.is_string()) fail(where, "expected a handle name or a 0-based index");
    const std::string name = v.get<std::string>();
    int found = -1;
    for (int j = 0; j < static_cast<int>(H_.names.size()); ++j)
      if (H_.names[j] == name) {
        if (found >= 0) fail(where, "handle name '" + name + "' is not unique");
        found = j;
      }
    if (found < 0) fail(where, "unknown handle '" + name + "'");
    return found;
  }

  Eigen::Vector3d vec(const json& v, const std::string& where) const {
    const int dim = H_.dim();
    if (!v.is_array() || static_cast<int>(v.size()) != dim)
      fail(where, "expected " + std::to_string(dim) + " numbers");
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int c = 0; c < dim; ++c) x(c) = number(v[c], where);
    return x;
  }

  double number(const json& v, const std::string& where) const {
    if (!v.is_number()) fail(where, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(where, "not a finite number");
    return x;
  }

  // [x, y, z, w] (unit quaternion), {"axis": [x,y,z], "angle": degrees}, or, in 2D, a
  // number of degrees about z.
  Eigen::Quaterniond rotation(const json& v, const std::string& where) const {
    if (v.is_number()) {
      if (H_.dim() != 2) fail(where, "an angle alone is a 2D rotation; in 3D give an axis");
      return Eigen::Quaterniond(
          Eigen::AngleAxisd(number(v, where) * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
    }
    if (v.is_array()) {
      if (v.size() != 4) fail(where, "a quaternion is 4 numbers [x, y, z, w]");
      Eigen::Quaterniond q(number(v[3], where), number(v[0], where), number(v[1], where),
                           number(v[2], where));
      if (!(std::abs(q.norm() - 1.0) <= 1e-6))
        fail(where, "not a unit quaternion (norm " + std::to_string(q.norm()) + ")");
      return q;
    }
    if (v.is_object()) {
      for (auto it = v.begin(); it != v.end(); ++it)
        if (it.key() != "axis" && it.key() != "angle") fail(where + "." + it.key(), "unknown key");
      if (!v.contains("axis") || !v.contains("angle"))
        fail(where, "an axis-angle rotation needs \"axis\" and \"angle\" (degrees)");
      const json& ax = v["axis"];
      if (!ax.is_array() || ax.size() != 3) fail(where + ".axis", "expected 3 numbers");
      Eigen::Vector3d a(number(ax[0], where), number(ax[1], where), number(ax[2], where));
      if (!(a.norm() > 0.0)) fail(where + ".axis", "zero axis");
      if (H_.dim() == 2 && (a.x() != 0.0 || a.y() != 0.0))
        fail(where + ".axis", "a 2D rotation is about z");
      return Eigen::Quaterniond(
          Eigen::AngleAxisd(number(v["angle"], where) * M_PI / 180.0, a.normalized()));
    }
    fail(where, "expected a quaternion [x, y, z, w], {\"axis\", \"angle\"} or (2D) degrees");
  }

  Eigen::Affine3d transform(const json& h, int j, const std::string& where) const {
    const int dim = H_.dim();
    Eigen::Affine3d A = Eigen::Affine3d::Identity();
    if (h.contains("matrix")) {
      if (h.contains("rotate") || h.contains("scale") || h.contains("translate") ||
          h.contains("pivot"))
        fail(where, "\"matrix\" excludes translate, rotate, scale and pivot");
      const json& M = h["matrix"];
      if (!M.is_array() || static_cast<int>(M.size()) != dim)
        fail(where + ".matrix", "expected " + std::to_string(dim) + " rows");
      for (int r = 0; r < dim; ++r) {
        if (!M[r].is_array() || static_cast<int>(M[r].size()) != dim + 1)
          fail(where + ".matrix", "expected rows of " + std::to_string(dim + 1) + " numbers");
        for (int c = 0; c < dim; ++c) A.linear()(r, c) = number(M[r][c], where + ".matrix");
        A.translation()(r) = number(M[r][dim], where + ".matrix");
      }
      return A;
    }
    // Pivot: the handle's rest position (point) or parent joint (bone), unless given.
    const int np = static_cast<int>(H_.P.size());
    Eigen::Vector3d pivot = Eigen::Vector3d::Zero();
    pivot.head(dim) = H_.C.row(j < np ? H_.P(j) : H_.BE(j - np, 0)).transpose();
    if (h.contains("pivot")) pivot = vec(h["pivot"], where + ".pivot");
    Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
    if (h.contains("scale")) {
      const json& s = h["scale"];
      if (s.is_number()) {
        S *= number(s, where + ".scale");
      } else {
        const Eigen::Vector3d d = vec(s, where + ".scale");
        for (int c = 0; c < dim; ++c) S(c, c) = d(c);
      }
    }
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (h.contains("rotate")) R = rotation(h["rotate"], where + ".rotate").toRotationMatrix();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    if (h.contains("translate")) t = vec(h["translate"], where + ".translate");
    // x' = R S (x - pivot) + pivot + t
    A.linear() = R * S;
    A.translation() = pivot + t - R * S * pivot;
    return A;
  }

  const std::string& path_;
  const Handles& H_;
};

}  // namespace

Pose read_pose(const std::string& path, const Handles& H) {
  const json root = io::parse_json(path, io::read_file(path));
  try {
    return PoseReader(path, H).read(root);
  } catch (const json::exception& e) {
    throw ParseError(path, 0, std::string("invalid pose: ") + e.what());
  }
}

}  // namespace bbw
