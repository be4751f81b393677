// Runs the bbw command line (BBW_CLI) from a test, capturing its exit code and stderr.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace bbw::test {

struct CliRun {
  int code;         // exit code, -1 when killed by a signal
  std::string err;  // what it printed on stderr
};

// Runs `bbw ARGS` with stderr and stdout captured in files under dir.
inline CliRun run_bbw(const std::string& args, const std::filesystem::path& dir) {
  const std::filesystem::path err = dir / "stderr.txt";
  const std::string cmd = std::string(BBW_CLI) + " " + args + " 2> " + err.string() + " > " +
                          (dir / "stdout.txt").string();
  const int status = std::system(cmd.c_str());
  std::ifstream f(err);
  std::stringstream ss;
  ss << f.rdbuf();
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()};
}

}  // namespace bbw::test
