// The subcommands of `bbw`, each a function of its parsed arguments returning an exit code.
#pragma once

#include <string>

#include "bbw/weights.hpp"

namespace bbw::cli {

struct WeightsArgs {
  std::string domain, handles, output, report;
  bool binary = false;
  BbwOptions options;
};
int run_weights(const WeightsArgs& a);

struct DemoArgs {
  std::string out_dir = "out/demo";
  std::string example = "gingerbread";
  int threads = 0;
};
int run_demo(const DemoArgs& a);

struct BenchWeightsArgs {
  std::string domain, handles;
  int repeat = 1;
  BbwOptions options;
};
int run_bench_weights(const BenchWeightsArgs& a);

}  // namespace bbw::cli
