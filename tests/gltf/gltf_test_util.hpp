// Shared pieces of the glTF tests: temporary folders, the Khronos validator (through node),
// running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

namespace gltf_test {

namespace fs = std::filesystem;

inline fs::path repo_root() {
  return fs::path(__FILE__).parent_path().parent_path().parent_path();
}

// A fresh temporary folder, removed at the end of the scope.
struct TempDir {
  fs::path path;
  TempDir() {
    std::random_device rd;
    path = fs::temp_directory_path() / ("bbw-gltf-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

struct Run {
  int rc = -1;
  std::string out;  // stdout and stderr together
};

inline Run run(const std::string& cmd) {
  Run r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline fs::path validator_script() {
  return repo_root() / "tools" / "gltf-validator" / "validate.mjs";
}

// Empty when the validator can run; otherwise why not.
inline std::string validator_missing() {
  if (!fs::exists(repo_root() / "tools/gltf-validator/node_modules/gltf-validator/package.json"))
    return "the glTF validator is not installed (run: bash scripts/validator.sh --install)";
  if (run("node --version").rc != 0) return "node is not on PATH";
  return {};
}

// The validator's report of `file` (JSON), or an object with "run_error".
inline nlohmann::json validate(const std::string& file) {
  const Run r = run("node " + quote(validator_script().string()) + " " + quote(file));
  const size_t brace = r.out.find('{');
  if ((r.rc != 0 && r.rc != 1) || brace == std::string::npos) return {{"run_error", r.out}};
  try {
    return nlohmann::json::parse(r.out.substr(brace));
  } catch (const std::exception& e) {
    return {{"run_error", std::string(e.what()) + ": " + r.out}};
  }
}

// Zero errors and zero warnings; the messages otherwise.
inline ::testing::AssertionResult validator_clean(const std::string& file) {
  const nlohmann::json rep = validate(file);
  if (rep.contains("run_error"))
    return ::testing::AssertionFailure()
           << file << ": the validator did not run: " << rep["run_error"].get<std::string>();
  const auto& is = rep["issues"];
  if (is["numErrors"].get<int>() == 0 && is["numWarnings"].get<int>() == 0)
    return ::testing::AssertionSuccess()
           << file << ": " << is["numInfos"] << " infos, " << is["numHints"] << " hints";
  return ::testing::AssertionFailure()
         << file << ": " << is["numErrors"] << " errors, " << is["numWarnings"] << " warnings:\n"
         << is["messages"].dump(1);
}

}  // namespace gltf_test

// Skips (fails when CI is set) when the validator cannot run.
#define REQUIRE_GLTF_VALIDATOR()                                                          \
  do {                                                                                    \
    const std::string why_ = gltf_test::validator_missing();                              \
    if (!why_.empty()) {                                                                  \
      if (std::getenv("CI")) FAIL() << why_ << " (CI is set: the validator is required)"; \
      GTEST_SKIP() << why_;                                                               \
    }                                                                                     \
  } while (0)
