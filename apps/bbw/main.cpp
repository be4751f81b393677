// bbw: bounded biharmonic weights from the command line.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <new>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

using namespace bbw;
using namespace bbw::cli;

namespace {

void add_solver_options(CLI::App* app, BbwOptions& opt, std::string& normalize) {
  app->add_option("--normalize", normalize, "partition of unity: divide | none | constraint")
      ->check(CLI::IsMember({"divide", "none", "constraint"}))
      ->capture_default_str();
  app->add_option("--tol", opt.tol, "accepted KKT relative residual")->capture_default_str();
  app->add_option("--max-iter", opt.max_iter, "active-set iterations per handle")
      ->capture_default_str();
  app->add_option("--threads", opt.threads, "worker threads (0: all cores)")->capture_default_str();
  app->add_option("--admm", opt.admm_iterations,
                  "ADMM iterations predicting the active sets (0: start from the unconstrained "
                  "solution)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bbw: bounded biharmonic weights for real-time deformation"};
  app.require_subcommand(1);

  WeightsArgs wa;
  std::string w_normalize = "divide";
  CLI::App* weights = app.add_subcommand("weights", "compute weights on a domain mesh");
  weights->add_option("DOMAIN", wa.domain, "tet mesh (.mesh, .node/.ele) or planar triangle mesh")
      ->required();
  weights->add_option("HANDLES", wa.handles, "handles (.tgf or .json)")->required();
  weights->add_option("-o,--output", wa.output, "weights file (.dmat or .csv)")->required();
  weights->add_flag("--binary", wa.binary, "binary .dmat");
  weights->add_option("--report", wa.report, "write a JSON report (sizes, statuses, KKT, timings)");
  add_solver_options(weights, wa.options, w_normalize);

  DemoArgs da;
  CLI::App* demo = app.add_subcommand("demo", "weights on a bundled example, with a picture");
  demo->add_option("-o,--output", da.out_dir, "output folder")->capture_default_str();
  demo->add_option("--example", da.example, "example name")
      ->check(CLI::IsMember(example_names()))
      ->capture_default_str();
  demo->add_option("--threads", da.threads, "worker threads (0: all cores)");

  CLI::App* bench = app.add_subcommand("bench", "benchmarks");
  bench->require_subcommand(1);
  BenchWeightsArgs ba;
  std::string b_normalize = "none";
  CLI::App* bench_w = bench->add_subcommand(
      "weights", "time the full BBW solve against the unconstrained solve (last line: JSON)");
  bench_w->add_option("DOMAIN", ba.domain)->required();
  bench_w->add_option("HANDLES", ba.handles)->required();
  bench_w->add_option("--repeat", ba.repeat, "runs (the best time of each is kept)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  add_solver_options(bench_w, ba.options, b_normalize);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }

  try {
    if (*weights) {
      wa.options.normalize = parse_normalize(w_normalize);
      return run_weights(wa);
    }
    if (*demo) return run_demo(da);
    if (*bench_w) {
      ba.options.normalize = parse_normalize(b_normalize);
      return run_bench_weights(ba);
    }
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "bbw: error: out of memory\n");
    return kResources;
  } catch (const Error& e) {
    std::fprintf(stderr, "bbw: error: %s\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bbw: internal error: %s\n", e.what());
    return kResources;
  }
  return kUsage;
}
