// The fuzz targets' entry point into the harness (fuzz_common.hpp, compiled once in
// fuzz_harness.cpp): feeds one input to the reader of `target`.
#pragma once

#include <string_view>

namespace bbw::fuzz {
bool run_fuzz_target(std::string_view target, std::string_view bytes);
}
