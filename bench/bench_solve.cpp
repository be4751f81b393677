// Google Benchmark of the kernels under `bbw bench weights`, on one domain's ADMM matrix
// Q_ff + rho I (bbw()'s automatic rho, the global fill-reducing ordering):
//   copy/...         a memcpy of the factor's bytes: the memory-bandwidth baseline;
//   factorize        symbolic and numeric factorisation (CHOLMOD, its BLAS threads);
//   solve/K/k        one solve of k right-hand sides (forward and backward) with kernel K:
//                    cholmod (CHOLMOD's own), avx2 / avx512 (ours; each the machine has);
//                    threads:2 is two threads solving at once with the same factor, as
//                    ADMM's batches do. bytes_per_second counts the factor read twice.
//   solve/team/k     one planned solve (CholmodFactor::team_solve) of k right-hand sides
//                    by one thread or both together; with threads:2 the time shown is
//                    half a solve's wall time (both threads count the solve).
// Every solve is checked (backward error <= 1e-12); a wrong one fails the run.
//
// Usage: bbw_bench [DOMAIN HANDLES | --example NAME] [--benchmark_* flags]
// Default: ../shared/data/rigs/hand.mesh and hand.tgf where present, else the bundled
// gingerbread example.
#include <benchmark/benchmark.h>

#include <atomic>
#include <barrier>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/qp.hpp"
#include "bbw/rig.hpp"
#include "bbw/weights.hpp"
#include "qp/cholmod_factor.hpp"
#include "qp/supernodal_solve.hpp"
#include "weights/sparse_util.hpp"

namespace {

using bbw::detail::SolveContext;

struct Setup {
  std::string name;
  int n = 0;                          // free vertices
  double rho = 0.0;                   // ADMM penalty
  bbw::detail::LowerCsc A;            // lower triangle of Q_ff(perm, perm)
  bbw::detail::CholmodFactor factor;  // of A + rho I
};

std::atomic<bool> g_failed{false};

// Domain and handles as `bbw weights` reads them, or a bundled example.
void load(const std::vector<std::string>& args, Eigen::MatrixXd& V, Eigen::MatrixXi& T,
          bbw::BoundaryConditions& bc, std::string& name) {
  const std::string data = BBW_SHARED_DATA;
  std::string example;
  std::vector<std::string> paths;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--example" && i + 1 < args.size())
      example = args[++i];
    else
      paths.push_back(args[i]);
  }
  if (paths.empty() && example.empty()) {
    if (std::filesystem::exists(data + "/rigs/hand.mesh"))
      paths = {data + "/rigs/hand.mesh", data + "/rigs/hand.tgf"};
    else
      example = "gingerbread";
  }
  if (!example.empty()) {
    const bbw::Example ex = bbw::make_example(example);
    V = ex.V;
    T = ex.T;
    bc = bbw::boundary_conditions(V, T, ex.H);
    name = "example " + example;
    return;
  }
  if (paths.size() != 2)
    throw bbw::InvalidInput("usage: bbw_bench [DOMAIN HANDLES | --example NAME] [--benchmark_*]");
  const bbw::Rig rig = bbw::read_rig(paths[0], paths[1]);
  V = rig.file.domain.V;
  T = rig.file.domain.T;
  bc = rig.bc;
  name = paths[0];
}

void prepare(Setup& s, const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
             const bbw::BoundaryConditions& bc) {
  const bbw::detail::Prepared p = bbw::detail::prepare(V, T, bc.b, bc.bc);
  const auto& Qff = p.blocks.Qff;
  s.n = static_cast<int>(p.free_ids.size());
  bbw::BoxQpOptions qo;  // bbw()'s automatic penalty
  qo.admm_rho_scale = bbw::automatic_admm_rho_scale(static_cast<int>(T.cols()), s.n);
  s.rho = qo.admm_penalty(Qff);
  const std::vector<int> perm = bbw::detail::fill_reducing_ordering(Qff);
  std::vector<int> scratch(s.n, -1);
  s.A = bbw::detail::principal_submatrix(Qff, perm, scratch);
  if (!s.factor.factorize(s.A, s.rho)) throw bbw::Error("Q_ff + rho I is not positive definite");
}

// Backward error of X: max |(A + rho I) X - B| / max (|A + rho I| |X| + |B|), with A given
// by its lower triangle (about n eps for a stable solve, whatever the conditioning).
double backward_error(const Setup& s, const Eigen::MatrixXd& X, const Eigen::MatrixXd& B) {
  Eigen::MatrixXd Y = s.rho * X, Z = s.rho * X.cwiseAbs();
  for (int c = 0; c < s.A.n; ++c)
    for (int t = s.A.p[c]; t < s.A.p[c + 1]; ++t) {
      const int r = s.A.i[t];
      const double a = s.A.x[t];
      Y.row(r) += a * X.row(c);
      Z.row(r) += std::abs(a) * X.row(c).cwiseAbs();
      if (r != c) {
        Y.row(c) += a * X.row(r);
        Z.row(c) += std::abs(a) * X.row(r).cwiseAbs();
      }
    }
  return (Y - B).cwiseAbs().maxCoeff() / (Z + B.cwiseAbs()).maxCoeff();
}

double factor_bytes(const Setup& s) {
  return s.factor.factor_nnz() * sizeof(double);
}

void bm_copy(benchmark::State& state, const Setup* s) {
  const size_t bytes = static_cast<size_t>(factor_bytes(*s));
  std::vector<char> a(bytes, 1), b(bytes, 0);
  for (auto _ : state) {
    std::memcpy(b.data(), a.data(), bytes);
    benchmark::DoNotOptimize(b.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(bytes));
}

void bm_factorize(benchmark::State& state, const Setup* s) {
  for (auto _ : state) {
    bbw::detail::CholmodFactor f;
    if (!f.factorize(s->A, s->rho)) {
      g_failed = true;
      state.SkipWithError("factorisation failed");
      break;
    }
  }
}

void bm_solve(benchmark::State& state, const Setup* s, SolveContext::Kernel kernel) {
  const int k = static_cast<int>(state.range(0));
  std::mt19937 rng(1234 + state.thread_index());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd B(s->n, k);
  for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = u(rng);
  Eigen::MatrixXd X(s->n, k);
  SolveContext context(kernel);
  for (auto _ : state) {
    state.PauseTiming();
    X = B;
    state.ResumeTiming();
    s->factor.solve(X, context);
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(2.0 * factor_bytes(*s)));
  if (const double e = backward_error(*s, X, B); !(e <= 1e-12)) {
    g_failed = true;
    char what[64];
    std::snprintf(what, sizeof(what), "backward error %.3g", e);
    state.SkipWithError(what);
  }
}

// One planned solve (CholmodFactor::team_solve) of k right-hand sides by a team of
// state.threads() threads: threads:2 is both threads on one solve, reading the factor
// once between them (compare with threads:2 of solve/K at k/2, two solves at once).
// The time includes each thread copying its half of the right-hand sides in.
void bm_team(benchmark::State& state, Setup* s) {
  const int k = static_cast<int>(state.range(0));
  const int members = state.threads(), member = state.thread_index();
  static Eigen::MatrixXd B, X;
  static std::barrier<>* barrier = nullptr;
  static bbw::detail::TeamSolveState team;
  if (member == 0) {
    std::mt19937 rng(1234);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    B.resize(s->n, k);
    for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = u(rng);
    X = B;
    delete barrier;
    barrier = new std::barrier<>(members);
    if (!s->factor.plan_team_solve()) {
      state.SkipWithError("no planned solve here");
      return;
    }
    s->factor.reserve_team_solve(team);
  }
  // Google Benchmark starts every thread's loop together, after the set-up above.
  const int r0 = s->n * member / members, r1 = s->n * (member + 1) / members;
  for (auto _ : state) {
    X.middleRows(r0, r1 - r0) = B.middleRows(r0, r1 - r0);
    if (members > 1) barrier->arrive_and_wait();
    s->factor.team_solve(X, team, member, members, barrier);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(2.0 * factor_bytes(*s) / members));
  if (member == 0) {
    if (const double e = backward_error(*s, X, B); !(e <= 1e-12)) {
      g_failed = true;
      char what[64];
      std::snprintf(what, sizeof(what), "backward error %.3g", e);
      state.SkipWithError(what);
    }
    double work[3];
    s->factor.team_plan_work(work);
    const double all = work[0] + work[1] + work[2];
    state.counters["bin0"] = work[0] / all;
    state.counters["bin1"] = work[1] / all;
    state.counters["top"] = work[2] / all;
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  std::vector<std::string> args(argv + 1, argv + argc);
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  bbw::BoundaryConditions bc;
  static Setup s;
  try {
    load(args, V, T, bc, s.name);
    prepare(s, V, T, bc);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bbw_bench: %s\n", e.what());
    return 2;
  }
  benchmark::AddCustomContext("domain", s.name);
  benchmark::AddCustomContext("free_vertices", std::to_string(s.n));
  benchmark::AddCustomContext("factor_nnz",
                              std::to_string(static_cast<long long>(s.factor.factor_nnz())));
  benchmark::AddCustomContext("rho", std::to_string(s.rho));

  benchmark::RegisterBenchmark("copy/factor_bytes", bm_copy, &s)->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("factorize", bm_factorize, &s)->Unit(benchmark::kMillisecond);
  using Kernel = SolveContext::Kernel;
  using bbw::detail::SolveIsa;
  std::vector<std::pair<std::string, Kernel>> kernels = {{"cholmod", Kernel::cholmod}};
  if (bbw::detail::supernodal_solve_available(SolveIsa::avx2))
    kernels.emplace_back("avx2", Kernel::avx2);
  if (bbw::detail::supernodal_solve_available(SolveIsa::avx512))
    kernels.emplace_back("avx512", Kernel::avx512);
  for (const auto& [name, kernel] : kernels) {
    auto* b = benchmark::RegisterBenchmark(("solve/" + name).c_str(), bm_solve, &s, kernel);
    b->Unit(benchmark::kMillisecond)->UseRealTime();
    for (int k : {1, 8, 16, 24, 32}) b->Arg(k);
    b->Threads(1)->Threads(2);
  }
  if (bbw::detail::supernodal_solve_available()) {
    auto* b = benchmark::RegisterBenchmark("solve/team", bm_team, &s);
    b->Unit(benchmark::kMillisecond)->UseRealTime();
    for (int k : {8, 16, 24, 32}) b->Arg(k);
    b->Threads(1)->Threads(2);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (g_failed) {
    std::fprintf(stderr, "bbw_bench: a benchmark failed its check (see above)\n");
    return 1;
  }
  return 0;
}
