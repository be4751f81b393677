#include "cli_common.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "bbw/error.hpp"
#include "resources.hpp"

namespace bbw::cli {

ProgressBar::ProgressBar() : tty_(isatty(STDERR_FILENO) != 0) {}
ProgressBar::~ProgressBar() {
  finish();
}

bool ProgressBar::update(double fraction, const char* stage) {
  if (interrupted()) return false;  // Ctrl-C: the library stops at its next check
  if (!tty_) return true;
  const int permille = static_cast<int>(fraction * 1000.0);
  if (permille == last_permille_ && last_stage_ == stage) return true;
  last_permille_ = permille;
  last_stage_ = stage;
  const int width = 30, filled = static_cast<int>(fraction * width + 0.5);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r%-12s [%s] %5.1f%%", stage, bar.c_str(), fraction * 100.0);
  std::fflush(stderr);
  drawn_ = true;
  return true;
}

ProgressFn ProgressBar::fn() {
  return [this](double f, const char* s) { return update(f, s); };
}

void ProgressBar::finish() {
  if (drawn_) {
    std::fprintf(stderr, "\n");
    drawn_ = false;
  }
}

void check_weights_format(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext != ".dmat" && ext != ".csv")
    throw Error(path + ": unknown weights format '" + ext + "' (use .dmat or .csv)");
}

void write_weights(const std::string& path, const Eigen::MatrixXd& W, bool binary) {
  check_weights_format(path);
  if (std::filesystem::path(path).extension() == ".dmat")
    write_dmat(path, W, binary);
  else
    write_csv(path, W);
}

void refuse_same_output(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return;
  namespace fs = std::filesystem;
  std::error_code ec1, ec2;
  const fs::path pa = fs::weakly_canonical(a, ec1), pb = fs::weakly_canonical(b, ec2);
  if (!ec1 && !ec2 && pa == pb)
    throw Error(a + ": given for two outputs; each output needs its own file");
}

void refuse_overwrite(const std::string& out, const std::string& in) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const std::string& file : domain_files(in))  // a TetGen input is two files
    if (fs::exists(out, ec) && fs::equivalent(out, file, ec))
      throw Error(out + ": refusing to overwrite an input file");
}

void refuse_overwrite_inputs(std::initializer_list<std::string> outputs,
                             std::initializer_list<std::string> inputs) {
  for (const std::string& out : outputs)
    if (!out.empty())
      for (const std::string& in : inputs) refuse_overwrite(out, in);
}

std::string weight_name(const Handles& H, int j) {
  if (j < static_cast<int>(H.names.size()) && !H.names[j].empty()) return H.names[j];
  return "handle " + std::to_string(j);
}

}  // namespace bbw::cli
