// Fuzz target "png" (see run_target in fuzz_common.hpp).
#include <cstddef>
#include <cstdint>

#include "fuzz_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)bbw::fuzz::run_fuzz_target("png",
                                   std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
