// Scratch files for the 2D shape and meshing tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace bbw::test2d {

// A fresh directory per test (suite, name and process id), so tests never share files.
inline std::filesystem::path temp_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path d = std::filesystem::temp_directory_path() /
                            (std::string("bbw_") + info->test_suite_name() + "_" + info->name() +
                             "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

// Writes text to temp_dir()/name and returns the path.
inline std::string write_text(const std::string& name, const std::string& text) {
  const std::filesystem::path p = temp_dir() / name;
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace bbw::test2d
