#include "huge_pages.hpp"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

namespace bbw::cli {

namespace {

constexpr const char* kTunable = "glibc.malloc.hugetlb";
constexpr const char* kRestarted = "BBW_RESTARTED_FOR_HUGE_PAGES";

// "always [madvise] never": glibc's hugetlb=1 uses madvise, so either of the first two.
bool kernel_offers_huge_pages() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  return std::getline(in, line) && line.find("[never]") == std::string::npos;
}

}  // namespace

void restart_with_huge_pages(char** argv) {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const std::string old = tunables ? tunables : "";
  if (old.find(kTunable) != std::string::npos || std::getenv(kRestarted) ||
      !kernel_offers_huge_pages())
    return;
  const std::string now = (old.empty() ? "" : old + ":") + kTunable + "=1";
  if (setenv("GLIBC_TUNABLES", now.c_str(), 1) != 0 || setenv(kRestarted, "1", 1) != 0) return;
  execv("/proc/self/exe", argv);
  // Still here: the restart failed; run as we are, with the environment as it was.
  unsetenv(kRestarted);
  if (tunables)
    setenv("GLIBC_TUNABLES", old.c_str(), 1);
  else
    unsetenv("GLIBC_TUNABLES");
}

bool malloc_uses_huge_pages() {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  return tunables && std::string(tunables).find(std::string(kTunable) + "=1") != std::string::npos;
}

}  // namespace bbw::cli
