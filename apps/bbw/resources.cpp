#include "resources.hpp"

#include <cctype>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "bbw/error.hpp"

namespace bbw::cli {

namespace {
volatile std::sig_atomic_t g_interrupted = 0;

extern "C" void on_interrupt(int sig) {
  g_interrupted = 1;
  std::signal(sig, SIG_DFL);
}
}  // namespace

double parse_bytes(const std::string& s) {
  const std::string bad = "'" + s + "' is not a memory size (e.g. 512M, 8G, 0 for no limit)";
  size_t pos = 0;
  double v = 0.0;
  try {
    v = std::stod(s, &pos);
  } catch (const std::exception&) {
    throw Error(bad);
  }
  if (!(v >= 0.0)) throw Error(bad);
  std::string unit = s.substr(pos);
  for (char& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (unit.size() > 1 && (unit.substr(1) == "IB" || unit.substr(1) == "B")) unit.resize(1);
  double scale = 1.0;
  if (unit.empty() || unit == "B")
    scale = 1.0;
  else if (unit == "K")
    scale = 1024.0;
  else if (unit == "M")
    scale = 1024.0 * 1024.0;
  else if (unit == "G")
    scale = 1024.0 * 1024.0 * 1024.0;
  else if (unit == "T")
    scale = 1024.0 * 1024.0 * 1024.0 * 1024.0;
  else
    throw Error(bad);
  return v * scale;
}

double available_memory() {
  std::ifstream in("/proc/meminfo");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    double kib = 0.0;
    if (ls >> key >> kib && key == "MemAvailable:") return kib * 1024.0;
  }
  return 0.0;
}

void install_interrupt_handler() {
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
}

bool interrupted() {
  return g_interrupted != 0;
}

}  // namespace bbw::cli
