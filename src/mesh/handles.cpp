// Handles: labels, validation and reduction to the domain's dimension.
#include "bbw/handles.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bbw/error.hpp"

namespace bbw {

namespace {

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The handle that uses row i of C, for messages.
std::string vertex_owner(const Handles& H, Eigen::Index i) {
  for (Eigen::Index j = 0; j < H.P.size(); ++j) {
    if (H.P(j) == i) return H.describe(static_cast<int>(j));
  }
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b) {
    for (Eigen::Index k = 0; k < H.BE.cols(); ++k) {
      if (H.BE(b, k) == i) {
        return H.describe(static_cast<int>(H.P.size() + b)) +
               (k == 0 ? " (parent joint)" : " (child joint)");
      }
    }
  }
  return "handle vertex " + std::to_string(i);
}

class Validator {
 public:
  Validator(const Handles& H, const std::string& source)
      : H_(H), prefix_(source.empty() ? std::string() : source + ": ") {}

  [[noreturn]] void fail(const std::string& reason) const { throw InvalidInput(prefix_ + reason); }

  void check_index(const std::string& what, int index) const {
    if (index < 0 || index >= H_.C.rows()) {
      fail(what + " references handle vertex " + std::to_string(index) + " but there are " +
           std::to_string(H_.C.rows()));
    }
  }

  // Rows of an index matrix of `cols` columns whose entries must be distinct point handles
  // (cage edges, cage faces, pseudo-edges) or merely valid (bones).
  void check_rows(const Eigen::MatrixXi& M, int cols, const char* what, bool points_only,
                  const std::vector<char>& is_point) const {
    if (M.rows() == 0) return;
    if (M.cols() != cols) {
      fail(std::string(what) + "s must have " + std::to_string(cols) + " columns, got " +
           std::to_string(M.cols()));
    }
    for (Eigen::Index r = 0; r < M.rows(); ++r) {
      const std::string label = std::string(what) + " " + std::to_string(r);
      for (Eigen::Index k = 0; k < cols; ++k) {
        check_index(label, M(r, k));
        if (points_only && !is_point[static_cast<std::size_t>(M(r, k))]) {
          fail(label + ": handle vertex " + std::to_string(M(r, k)) + " (" +
               vertex_owner(H_, M(r, k)) + ") is not a point handle");
        }
        for (Eigen::Index l = 0; l < k; ++l) {
          if (M(r, l) == M(r, k)) {
            fail(label + " uses handle vertex " + std::to_string(M(r, k)) + " twice");
          }
        }
      }
    }
  }

  void run() const {
    const int nw = H_.num_weights();
    if (nw == 0) fail("no handles");
    if (H_.C.rows() > 0 && H_.C.cols() != 2 && H_.C.cols() != 3) {
      fail("handle positions must have 2 or 3 columns, got " + std::to_string(H_.C.cols()));
    }
    for (Eigen::Index i = 0; i < H_.C.rows(); ++i) {
      if (!H_.C.row(i).allFinite())
        fail(vertex_owner(H_, i) + " has a position that is not finite");
    }
    std::vector<int> point_of(static_cast<std::size_t>(H_.C.rows()), -1);
    std::vector<char> is_point(static_cast<std::size_t>(H_.C.rows()), 0);
    for (Eigen::Index j = 0; j < H_.P.size(); ++j) {
      const std::string label = H_.describe(static_cast<int>(j));
      check_index(label, H_.P(j));
      int& other = point_of[static_cast<std::size_t>(H_.P(j))];
      if (other >= 0) fail(label + " uses the same handle vertex as " + H_.describe(other));
      other = static_cast<int>(j);
      is_point[static_cast<std::size_t>(H_.P(j))] = 1;
    }
    if (H_.BE.rows() > 0 && H_.BE.cols() != 2) {
      fail("bones must have 2 columns, got " + std::to_string(H_.BE.cols()));
    }
    for (Eigen::Index b = 0; b < H_.BE.rows(); ++b) {
      const std::string label = H_.describe(static_cast<int>(H_.P.size() + b));
      check_index(label, H_.BE(b, 0));
      check_index(label, H_.BE(b, 1));
      if (H_.BE(b, 0) == H_.BE(b, 1)) {
        fail(label + " joins handle vertex " + std::to_string(H_.BE(b, 0)) + " to itself");
      }
    }
    check_rows(H_.CE, 2, "cage edge", true, is_point);
    check_rows(H_.CF, 3, "cage face", true, is_point);
    check_rows(H_.PE, 2, "pseudo-edge", true, is_point);
    if (!H_.names.empty() && static_cast<int>(H_.names.size()) != nw) {
      fail("there are " + std::to_string(H_.names.size()) + " names for " + std::to_string(nw) +
           " handles");
    }
    if (H_.depth.size() > 0 && H_.depth.size() != nw) {
      fail("there are " + std::to_string(H_.depth.size()) + " depth values for " +
           std::to_string(nw) + " handles");
    }
    for (Eigen::Index j = 0; j < H_.depth.size(); ++j) {
      if (!std::isfinite(H_.depth(j))) {
        fail(H_.describe(static_cast<int>(j)) + " has a depth that is not finite");
      }
    }
  }

 private:
  const Handles& H_;
  std::string prefix_;
};

}  // namespace

std::string Handles::describe(int j) const {
  std::string label;
  if (j >= 0 && j < P.size()) {
    label = "point handle " + std::to_string(j);
  } else if (j >= P.size() && j < num_weights()) {
    label = "bone " + std::to_string(j - P.size());
  } else {
    return "handle " + std::to_string(j);
  }
  if (j < static_cast<int>(names.size()) && !names[static_cast<std::size_t>(j)].empty()) {
    label += " ('" + names[static_cast<std::size_t>(j)] + "')";
  }
  return label;
}

void validate_handles(const Handles& H, const std::string& source) {
  Validator(H, source).run();
}

Handles handles_for_dim(const Handles& H, int dim, double plane_z, double tol) {
  if (dim != 2 && dim != 3) {
    throw InvalidInput("the domain's dimension must be 2 or 3, got " + std::to_string(dim));
  }
  if (H.dim() == dim) return H;
  if (H.dim() != 3 || dim != 2) {
    throw InvalidInput("the handles are " + std::to_string(H.dim()) + "D but the domain is " +
                       std::to_string(dim) + "D");
  }
  double extent = 0.0;
  if (H.C.rows() > 0) {
    extent = (H.C.colwise().maxCoeff() - H.C.colwise().minCoeff()).norm();
  }
  const double limit = tol * std::max(extent, 1e-300);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i) {
    const double off = std::abs(H.C(i, 2) - plane_z);
    if (!(off <= limit)) {
      throw InvalidInput(vertex_owner(H, i) + " lies at z = " + format_number(H.C(i, 2)) +
                         ", off the planar domain's z = " + format_number(plane_z) +
                         " (tolerance " + format_number(limit) + ")");
    }
  }
  Handles out = H;
  out.C = H.C.leftCols(2);
  return out;
}

}  // namespace bbw
