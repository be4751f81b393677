// The harness, compiled once for every fuzz target (with the aborting BBW_FUZZ_FINDING).
#include "fuzz_harness.hpp"

#include "fuzz_common.hpp"

namespace bbw::fuzz {
bool run_fuzz_target(std::string_view target, std::string_view bytes) {
  return run_target(target, bytes);
}
}  // namespace bbw::fuzz
