// The one entry point to TetGen (AGPL-3.0, Hang Si). Nothing else in the project includes
// tetgen.h: this target (bbw_tetgen) is the only code linked against libtet.
#pragma once

#include <Eigen/Core>
#include <string>

namespace bbw::tetgen {

struct TetgenResult {
  Eigen::MatrixXd V;    // #V by 3 output vertices; the input points come first, in order
  Eigen::MatrixXi T;    // #T by 4 tets (0-based), positively oriented
  int code = 0;         // 0: success; otherwise TetGen's exit code (3: self-intersection, ...)
  std::string message;  // what the code means ("" on success)
  bool ok() const { return code == 0; }
};

// Tetrahedralises the piecewise linear complex of the points (#P by 3) and triangle facets
// (#F by 3, 0-based; may be empty: then the Delaunay tetrahedralisation of the points).
// `switches` are TetGen's command-line switches without the dash ("pq1.5a0.01YQ"); "z"
// (0-based) is added. Never prints when "Q" is among the switches; failures come back as a
// code and message, never as an exception from TetGen.
TetgenResult tetrahedralize(const Eigen::MatrixXd& points, const Eigen::MatrixXi& faces,
                            const std::string& switches);

}  // namespace bbw::tetgen
