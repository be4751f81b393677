// Shared pieces of the bbw command line: exit codes, progress bar, loading inputs.
#pragma once

#include <Eigen/Core>
#include <string>

#include "bbw/boundary_conditions.hpp"
#include "bbw/handles.hpp"
#include "bbw/io.hpp"
#include "bbw/weights.hpp"

namespace bbw::cli {

// Exit codes (documented in the README).
enum ExitCode : int {
  kOk = 0,
  kUsage = 1,         // bad command line
  kBadInput = 2,      // a file or its contents are invalid
  kNotConverged = 3,  // the solver stopped without certifying its answer
  kResources = 4,     // out of memory or another system failure
};

// A progress bar on stderr when it is a terminal; nothing otherwise.
class ProgressBar {
 public:
  ProgressBar();
  ~ProgressBar();
  // Suitable as a ProgressFn.
  bool update(double fraction, const char* stage);
  ProgressFn fn();
  void finish();

 private:
  bool tty_;
  int last_permille_ = -1;
  std::string last_stage_;
  bool drawn_ = false;
};

// A domain and its handles, matched: what `weights` and `bench` start from.
struct Rig {
  DomainFile file;
  Handles handles;  // in the domain's dimension
  BoundaryConditions bc;
};
Rig load_rig(const std::string& domain_path, const std::string& handles_path);

// Writes W by the extension of path: ".dmat" (ASCII, or binary when `binary`) or ".csv".
void write_weights(const std::string& path, const Eigen::MatrixXd& W, bool binary);

// Throws Error when `out` names the same file as `in`.
void refuse_overwrite(const std::string& out, const std::string& in);

// Names of the weight functions (from the handles, or "handle j").
std::string weight_name(const Handles& H, int j);

}  // namespace bbw::cli
