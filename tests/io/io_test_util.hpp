// Shared helpers of the I/O tests: a scratch directory, file writers, and a check that a
// reader fails with a ParseError naming the file (and the line, where it applies).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "bbw/error.hpp"

namespace bbw::test {

// A fresh directory under the system's temp directory, removed with its contents.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    const auto base = std::filesystem::temp_directory_path();
    for (int attempt = 0; attempt < 100; ++attempt) {
      path_ = base / ("bbw-io-test-" + std::to_string(rd()) + std::to_string(rd()));
      if (std::filesystem::create_directory(path_)) return;
    }
    throw std::runtime_error("cannot create a temporary directory");
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

  // Writes `contents` (bytes as is) to `name` and returns its path.
  std::string write(const std::string& name, const std::string& contents) const {
    const std::string p = file(name);
    std::ofstream out(p, std::ios::binary);
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    return p;
  }

 private:
  std::filesystem::path path_;
};

inline std::string shared_data() {
  return BBW_SHARED_DATA;
}
inline bool have_shared_data() {
  return std::filesystem::exists(BBW_SHARED_DATA "/README.md");
}

#define BBW_REQUIRE_SHARED_DATA()                                                      \
  do {                                                                                 \
    if (!::bbw::test::have_shared_data()) {                                            \
      GTEST_SKIP() << "shared data folder " << BBW_SHARED_DATA << " is not available"; \
    }                                                                                  \
  } while (0)

// Runs f and checks it throws a ParseError for `path` at `line` (0: no line) whose reason
// contains `reason_part`.
template <class F>
void check_parse_error(F&& f, const std::string& path, long line, const std::string& reason_part) {
  try {
    f();
    ADD_FAILURE() << "expected a ParseError containing \"" << reason_part << "\"";
  } catch (const ParseError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.file(), path) << what;
    EXPECT_EQ(e.line(), line) << what;
    EXPECT_NE(what.find(path), std::string::npos) << what;
    if (line > 0) {
      EXPECT_NE(what.find(path + ":" + std::to_string(line) + ": "), std::string::npos) << what;
    }
    EXPECT_NE(e.reason().find(reason_part), std::string::npos)
        << "reason \"" << e.reason() << "\" lacks \"" << reason_part << "\"";
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a ParseError, got: " << e.what();
  }
}

#define EXPECT_PARSE_ERROR(statement, path, line, reason_part)                                 \
  do {                                                                                         \
    SCOPED_TRACE(reason_part);                                                                 \
    ::bbw::test::check_parse_error([&] { (void)(statement); }, (path), (line), (reason_part)); \
  } while (0)

// Runs f and checks it throws InvalidInput whose message contains every part.
template <class F>
void check_invalid_input(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    for (const std::string& p : parts) {
      EXPECT_NE(what.find(p), std::string::npos) << "\"" << what << "\" lacks \"" << p << "\"";
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InvalidInput, got: " << e.what();
  }
}

#define EXPECT_INVALID_INPUT(statement, ...) \
  ::bbw::test::check_invalid_input([&] { (void)(statement); }, {__VA_ARGS__})

// One row of a reader's error table: file contents, the line the error must name (0:
// none) and a part of the reason.
struct TextErrorCase {
  std::string text;
  long line;
  std::string reason;
};

}  // namespace bbw::test
