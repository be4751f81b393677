// The box-QP solver against an independent method on small problems, its statuses, and
// agreement between its paths (threads, warm starts).
#include <gtest/gtest.h>

#include <dlfcn.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <atomic>
#include <barrier>
#include <chrono>
#include <limits>
#include <memory>
#include <random>
#include <thread>

#include "bbw/error.hpp"
#include "bbw/qp.hpp"
#include "qp/cholmod_factor.hpp"
#include "qp/parallel.hpp"
#include "qp/supernodal_solve.hpp"

namespace {

using SpMat = Eigen::SparseMatrix<double>;

// L^2 + eps I for the n by n matrix L given by its triplets.
SpMat squared_plus(const std::vector<Eigen::Triplet<double>>& t, int n, double eps) {
  SpMat L(n, n);
  L.setFromTriplets(t.begin(), t.end());
  SpMat Q = L * L;
  SpMat I(n, n);
  I.setIdentity();
  Q += eps * I;
  return Q;
}

// A 1D bilaplacian-like SPD matrix: (D^T D)^2 + eps I on a chain of n nodes.
SpMat chain_bilaplacian(int n, double eps) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.0);
    if (i > 0) t.emplace_back(i, i - 1, -1.0);
    if (i + 1 < n) t.emplace_back(i, i + 1, -1.0);
  }
  return squared_plus(t, n, eps);
}

// The 5-point Laplacian of an m x m grid, squared, plus eps I: a bilaplacian whose
// factor's tree branches (a chain's does not), so a team plan has two real parts.
SpMat grid_bilaplacian(int m, double eps) {
  const int n = m * m;
  std::vector<Eigen::Triplet<double>> t;
  for (int y = 0; y < m; ++y)
    for (int x = 0; x < m; ++x) {
      const int i = y * m + x;
      t.emplace_back(i, i, 4.0);
      if (x > 0) t.emplace_back(i, i - 1, -1.0);
      if (x + 1 < m) t.emplace_back(i, i + 1, -1.0);
      if (y > 0) t.emplace_back(i, i - m, -1.0);
      if (y + 1 < m) t.emplace_back(i, i + m, -1.0);
    }
  return squared_plus(t, n, eps);
}

// Projected Gauss-Seidel run to a fixed point: slow, simple and independent.
Eigen::VectorXd projected_gauss_seidel(const SpMat& A, const Eigen::VectorXd& r) {
  const Eigen::MatrixXd D = Eigen::MatrixXd(A);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(r.size());
  for (int sweep = 0; sweep < 200000; ++sweep) {
    double change = 0.0;
    for (int i = 0; i < x.size(); ++i) {
      const double gi = D.row(i).dot(x) - r[i];
      const double xi = std::clamp(x[i] - gi / D(i, i), 0.0, 1.0);
      change = std::max(change, std::abs(xi - x[i]));
      x[i] = xi;
    }
    if (change < 1e-15) break;
  }
  return x;
}

// Every unusable option is refused by name, before any work.
TEST(BoxQp, InvalidOptionsAreRejected) {
  const SpMat A = chain_bilaplacian(10, 1e-2);
  const Eigen::MatrixXd R = Eigen::MatrixXd::Ones(10, 1);
  std::string why;
  EXPECT_TRUE(bbw::BoxQpOptions().is_valid(&why)) << why;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Bad {
    const char* name;
    void (*set)(bbw::BoxQpOptions&, double);
    std::vector<double> values;
  };
  const std::vector<Bad> cases = {
      {"tol", [](bbw::BoxQpOptions& o, double v) { o.tol = v; }, {0.0, -1e-8, nan, inf}},
      {"max_iter", [](bbw::BoxQpOptions& o, double v) { o.max_iter = int(v); }, {0.0, -1.0}},
      {"threads", [](bbw::BoxQpOptions& o, double v) { o.threads = int(v); }, {-1.0}},
      {"admm_iterations",
       [](bbw::BoxQpOptions& o, double v) { o.admm_iterations = int(v); },
       {-1.0}},
      {"admm_tol", [](bbw::BoxQpOptions& o, double v) { o.admm_tol = v; }, {-1.0, nan}},
      {"admm_rho", [](bbw::BoxQpOptions& o, double v) { o.admm_rho = v; }, {-1.0, nan, inf}},
      {"admm_rho_scale",
       [](bbw::BoxQpOptions& o, double v) {
         o.admm_iterations = 10;
         o.admm_rho_scale = v;
       },
       {0.0, -1.0, nan}},
      {"local_rings", [](bbw::BoxQpOptions& o, double v) { o.local_rings = int(v); }, {-1.0}},
      {"local_fraction",
       [](bbw::BoxQpOptions& o, double v) { o.local_fraction = v; },
       {0.0, -0.5, 1.5, nan}},
      {"small_change", [](bbw::BoxQpOptions& o, double v) { o.small_change = v; }, {-0.1, nan}},
      {"team_solve_min_entries",
       [](bbw::BoxQpOptions& o, double v) { o.team_solve_min_entries = v; },
       {-1.0, nan}},
      {"max_memory", [](bbw::BoxQpOptions& o, double v) { o.max_memory = v; }, {-1.0, inf}},
  };
  for (const Bad& c : cases)
    for (double v : c.values) {
      SCOPED_TRACE(std::string(c.name) + " = " + std::to_string(v));
      bbw::BoxQpOptions o;
      c.set(o, v);
      why.clear();
      EXPECT_FALSE(o.is_valid(&why));
      EXPECT_EQ(why.rfind(c.name, 0), 0u) << why;  // the message starts with the name
      try {
        (void)bbw::solve_box_qp(A, R, {}, o);
        ADD_FAILURE() << "no exception";
      } catch (const bbw::InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find(c.name), std::string::npos) << e.what();
      }
    }
  // A scale of 0 is fine where it is not used: without ADMM, or with rho given.
  bbw::BoxQpOptions o;
  o.admm_rho_scale = 0.0;
  EXPECT_TRUE(o.is_valid(&why)) << why;
  o.admm_iterations = 10;
  o.admm_rho = 1.0;
  EXPECT_TRUE(o.is_valid(&why)) << why;
}

// The penalty ADMM factorises with: the one given, else the scale times mean(diag A).
TEST(BoxQp, AdmmPenaltyIsGivenOrScaledMeanDiagonal) {
  const SpMat A = chain_bilaplacian(10, 1e-2);
  bbw::BoxQpOptions o;
  o.admm_rho_scale = 0.5;
  EXPECT_DOUBLE_EQ(o.admm_penalty(A), 0.5 * A.diagonal().mean());
  o.admm_rho = 3.0;
  EXPECT_EQ(o.admm_penalty(A), 3.0);
}

TEST(BoxQp, MatchesProjectedGaussSeidelOnChain) {
  const int n = 40;
  const SpMat A = chain_bilaplacian(n, 1e-2);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd R(n, 3);
  for (int i = 0; i < R.size(); ++i) R.data()[i] = u(rng);
  R.col(2) *= 0.01;  // mostly inside the box
  bbw::BoxQpOptions opt;
  opt.tol = 1e-12;
  opt.admm_iterations = 0;
  const bbw::BoxQpResult res = bbw::solve_box_qp(A, R, {}, opt);
  for (int j = 0; j < R.cols(); ++j) {
    SCOPED_TRACE(j);
    EXPECT_EQ(res.columns[j].status, bbw::SolveStatus::converged);
    EXPECT_LE(res.columns[j].kkt, 1e-12);
    const Eigen::VectorXd ref = projected_gauss_seidel(A, R.col(j));
    EXPECT_LT((res.X.col(j) - ref).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_GE(res.X.col(j).minCoeff(), 0.0);
    EXPECT_LE(res.X.col(j).maxCoeff(), 1.0);
    EXPECT_LE(bbw::projected_gradient_norm(A, res.X.col(j), R.col(j)), 1e-10);
  }
  // The constrained columns really touch the bounds (the test is not vacuous).
  EXPECT_GT(res.columns[0].at_lower + res.columns[0].at_upper, 0);
}

TEST(BoxQp, UnconstrainedMatchesEigenCholesky) {
  const SpMat A = chain_bilaplacian(50, 1e-3);
  const Eigen::MatrixXd R = Eigen::MatrixXd::Random(50, 4);
  Eigen::SimplicialLDLT<SpMat> ldlt(A);
  const Eigen::MatrixXd ref = ldlt.solve(R);
  const Eigen::MatrixXd X = bbw::solve_unconstrained(A, R);
  EXPECT_LT((X - ref).cwiseAbs().maxCoeff(), 1e-9 * ref.cwiseAbs().maxCoeff());
}

TEST(BoxQp, ThreadsAndWarmStartsAgree) {
  const int n = 60;
  const SpMat A = chain_bilaplacian(n, 1e-2);
  const Eigen::MatrixXd R = 3.0 * Eigen::MatrixXd::Random(n, 5);
  bbw::BoxQpOptions a;
  a.tol = 1e-12;
  a.threads = 1;
  a.admm_iterations = 0;
  bbw::BoxQpOptions b = a;
  b.threads = 2;
  b.admm_iterations = 30;
  b.admm_rho_scale = 1e-2;
  const auto ra = bbw::solve_box_qp(A, R, {}, a);
  const auto rb = bbw::solve_box_qp(A, R, {}, b);
  EXPECT_LT((ra.X - rb.X).cwiseAbs().maxCoeff(), 1e-9);
  for (const auto& c : rb.columns) EXPECT_EQ(c.status, bbw::SolveStatus::converged);
}

// Options for the ADMM tests: two threads, a penalty that suits the chain operators.
bbw::BoxQpOptions admm_options(double tol, int admm_iterations, double admm_tol) {
  bbw::BoxQpOptions o;
  o.tol = tol;
  o.threads = 2;
  o.admm_iterations = admm_iterations;
  o.admm_tol = admm_tol;
  o.admm_rho_scale = 1e-2;
  return o;
}

// The layouts a test compares with one worker's answers: two workers stepping batches
// re-formed as columns leave ADMM, and two with one batch of all columns.
std::array<bbw::BoxQpOptions, 2> two_worker_layouts(bbw::BoxQpOptions o) {
  o.threads = 2;
  bbw::BoxQpOptions one_batch = o;
  one_batch.admm_parallel_columns = false;
  return {o, one_batch};
}

// Each column's ADMM and exact phase depend on nothing but the column: however the
// workers batch the columns (one worker, two with batches re-formed as columns leave ADMM,
// or one batch of all), the answers and iteration counts are the same, bit for bit.
TEST(BoxQp, AdmmBatchingDoesNotChangeAnyColumn) {
  const int n = 90, k = 20;
  const SpMat A = chain_bilaplacian(n, 1e-3);
  const Eigen::MatrixXd R = 2.0 * Eigen::MatrixXd::Random(n, k);
  bbw::BoxQpOptions a = admm_options(1e-10, 300, 1e-9);
  a.threads = 1;
  const auto ra = bbw::solve_box_qp(A, R, {}, a);
  for (const auto& o : two_worker_layouts(a)) {
    const auto r = bbw::solve_box_qp(A, R, {}, o);
    EXPECT_EQ(r.admm_iterations, ra.admm_iterations);
    EXPECT_EQ((r.X - ra.X).cwiseAbs().maxCoeff(), 0.0);
    for (int j = 0; j < k; ++j) {
      EXPECT_EQ(r.columns[j].iterations, ra.columns[j].iterations);
      EXPECT_EQ(r.columns[j].status, bbw::SolveStatus::converged);
    }
  }
  EXPECT_GT(ra.admm_iterations, 20);
}

// The exact phase certifies its start before it solves anything: a prediction already
// within the tolerance is returned without a factorisation, and one a few violated
// equations away is finished by a local step around them.
// The exact phase certifies its start before it solves anything: an ADMM prediction
// already within the tolerance is returned without a factorisation, and one a few
// violated equations away is finished by local steps only (the first one included).
TEST(BoxQp, ExactPhaseCertifiesItsStartFirst) {
  const int n = 200, k = 4;
  const SpMat A = chain_bilaplacian(n, 1e-3);
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, k);  // point loads, like handles
  for (int j = 0; j < k; ++j) R((j * n) / k + 3, j) = 1.0;
  bbw::BoxQpOptions plain = admm_options(1e-8, 0, 0.0);
  const auto pdas = bbw::solve_box_qp(A, R, {}, plain);
  for (double admm_tol : {1e-10, 1e-8}) {
    SCOPED_TRACE(admm_tol);
    const auto r = bbw::solve_box_qp(A, R, {}, admm_options(1e-8, 3000, admm_tol));
    for (const auto& c : r.columns) {
      EXPECT_EQ(c.status, bbw::SolveStatus::converged);
      EXPECT_LE(c.kkt, 1e-8);
      if (admm_tol < 1e-9) {
        EXPECT_EQ(c.iterations, 0);
      } else {
        EXPECT_GE(c.iterations, 1);
        EXPECT_EQ(c.local_iterations, c.iterations);
      }
    }
    EXPECT_LT((r.X - pdas.X).cwiseAbs().maxCoeff(), 1e-6);
  }
}

// ADMM in batches of columns predicts what one batch of all columns does, also where the
// columns need several batches of at most 32 (70 columns; one batch of all of them goes
// through CHOLMOD's solve, so equal only to rounding): the same certified answers.
TEST(BoxQp, ParallelAdmmGroupsAgreeWithOneLoop) {
  const int n = 80;
  const SpMat A = chain_bilaplacian(n, 1e-3);
  for (int k : {7, 70}) {
    SCOPED_TRACE(k);
    const Eigen::MatrixXd R = 2.0 * Eigen::MatrixXd::Random(n, k);
    bbw::BoxQpOptions a = admm_options(1e-12, 200, 1e-10);
    a.admm_parallel_columns = false;
    bbw::BoxQpOptions b = a;
    b.admm_parallel_columns = true;
    const auto ra = bbw::solve_box_qp(A, R, {}, a);
    const auto rb = bbw::solve_box_qp(A, R, {}, b);
    EXPECT_GT(rb.admm_iterations, 10);
    EXPECT_NEAR(ra.admm_iterations, rb.admm_iterations, 5);
    EXPECT_LT((ra.X - rb.X).cwiseAbs().maxCoeff(), 1e-9);
    for (int j = 0; j < R.cols(); ++j) {
      EXPECT_EQ(rb.columns[j].status, bbw::SolveStatus::converged);
      EXPECT_LE(rb.columns[j].kkt, 1e-12);
      // So close a prediction leaves (nearly) nothing for the exact phase.
      EXPECT_LE(rb.columns[j].iterations, 2);
    }
  }
}

// A team plan splits the tree into two parts that both carry work and a top; its solve
// agrees with the factor's own solve to rounding, and gives the same bits for a column
// whatever the team's size (1 or 2 threads), the batch's width and the other columns.
TEST(BoxQp, TeamSolveAgreesWithTheSolveAndWithItself) {
  const SpMat A = grid_bilaplacian(40, 1e-3);
  const int n = static_cast<int>(A.rows());
  const std::vector<int> perm = bbw::detail::fill_reducing_ordering(A);
  std::vector<int> scratch(n, -1);
  const bbw::detail::LowerCsc low = bbw::detail::principal_submatrix(A, perm, scratch);
  bbw::detail::CholmodFactor f;
  ASSERT_TRUE(f.factorize(low, 0.5));
  if (!f.plan_team_solve()) GTEST_SKIP() << "no supernodal kernel on this machine";
  double work[3];
  f.team_plan_work(work);
  EXPECT_GT(work[0], 0.0);
  EXPECT_GT(work[1], 0.0);
  EXPECT_GT(work[2], 0.0);
  EXPECT_LT(std::max(work[0], work[1]), 0.8 * (work[0] + work[1] + work[2]));
  const Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, 32);
  bbw::detail::TeamSolveState one, two;
  f.reserve_team_solve(one);
  f.reserve_team_solve(two);
  for (int k : {1, 5, 8, 13, 32}) {
    SCOPED_TRACE(k);
    Eigen::MatrixXd X1 = B.leftCols(k), X2 = B.leftCols(k), X = B.leftCols(k);
    f.team_solve(X1, one, 0, 1, nullptr);
    f.solve(X);
    EXPECT_LT((X1 - X).cwiseAbs().maxCoeff(), 1e-10 * X.cwiseAbs().maxCoeff());
    std::barrier<> barrier(2);
    std::thread helper([&] { f.team_solve(X2, two, 1, 2, &barrier); });
    f.team_solve(X2, two, 0, 2, &barrier);
    helper.join();
    EXPECT_EQ((X2 - X1).cwiseAbs().maxCoeff(), 0.0);
    // The first column alone: the same bits as within the batch.
    Eigen::MatrixXd x0 = B.leftCols(1);
    f.team_solve(x0, one, 0, 1, nullptr);
    EXPECT_EQ((x0.col(0) - X1.col(0)).cwiseAbs().maxCoeff(), 0.0);
  }
}

// ADMM with the team plan (forced on a small problem: its threshold at 0 entries) gives
// the same predictions, bit for bit, on 1 or 2 threads and in one batch (a loose
// tolerance returns them as they are: the exact phase's factorisations use BLAS threads
// on 1 worker and not on 2, so their rounding may differ); certified at a tight one like
// the answers without the plan, and equal to them within the certificate's reach.
TEST(BoxQp, AdmmTeamGivesTheSameAnswersOnAnyThreadCount) {
  const SpMat A = grid_bilaplacian(30, 1e-3);
  const int n = static_cast<int>(A.rows()), k = 12;
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, k);  // point loads, like handles
  for (int j = 0; j < k; ++j) R((j * n) / k + 7, j) = 1e3;
  bbw::BoxQpOptions loose = admm_options(1e-3, 300, 1e-9);
  loose.threads = 1;
  loose.team_solve_min_entries = 0.0;
  const auto r1 = bbw::solve_box_qp(A, R, {}, loose);
  for (int j = 0; j < k; ++j) EXPECT_EQ(r1.columns[j].iterations, 0);
  for (const auto& o : two_worker_layouts(loose)) {
    const auto r = bbw::solve_box_qp(A, R, {}, o);
    EXPECT_EQ(r.admm_iterations, r1.admm_iterations);
    EXPECT_EQ((r.X - r1.X).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_GT(r1.admm_iterations, 20);
  bbw::BoxQpOptions tight = loose;
  tight.threads = 2;
  tight.tol = 1e-10;
  bbw::BoxQpOptions plain = tight;
  plain.team_solve_min_entries = std::numeric_limits<double>::infinity();
  const auto rt = bbw::solve_box_qp(A, R, {}, tight);
  const auto rp = bbw::solve_box_qp(A, R, {}, plain);
  EXPECT_LT((rt.X - rp.X).cwiseAbs().maxCoeff(), 1e-6);
  for (int j = 0; j < k; ++j) {
    EXPECT_EQ(rt.columns[j].status, bbw::SolveStatus::converged);
    EXPECT_LE(rt.columns[j].kkt, 1e-10);
  }
}

// Several threads solving with one factor, each with its own context, get what the
// factor's own solve gives.
TEST(BoxQp, SharedFactorSolvesFromThreads) {
  const SpMat A = chain_bilaplacian(300, 1e-3);
  std::vector<int> all(300), scratch(300, -1);
  for (int i = 0; i < 300; ++i) all[i] = i;
  bbw::detail::CholmodFactor f;
  ASSERT_TRUE(f.factorize(bbw::detail::principal_submatrix(A, all, scratch)));
  const Eigen::MatrixXd R = Eigen::MatrixXd::Random(300, 3);
  Eigen::MatrixXd ref = R;
  f.solve(ref);
  std::vector<Eigen::MatrixXd> out(8, R);
  std::vector<std::unique_ptr<bbw::detail::SolveContext>> ctx(2);
  for (auto& c : ctx) c = std::make_unique<bbw::detail::SolveContext>();
  bbw::detail::parallel_for(8, 2, [&](int j, int w) {
    for (int rep = 0; rep < 3; ++rep) {  // the context's reused arrays
      out[j] = R;
      f.solve(out[j], *ctx[w]);
    }
  });
  for (const auto& X : out) EXPECT_EQ((X - ref).cwiseAbs().maxCoeff(), 0.0);
}

// A factorisation turns CHOLMOD's OpenMP regions serial for its own duration only (what
// that buys is measured by `bbw bench weights`, README): the calling thread gets its own
// OpenMP setting back, on the caller's thread and on a worker's.
TEST(BoxQp, FactorisationLeavesTheCallersOpenMpSettingAlone) {
  using GetFn = int (*)();
  using SetFn = void (*)(int);
  auto get = reinterpret_cast<GetFn>(dlsym(RTLD_DEFAULT, "omp_get_max_active_levels"));
  auto set = reinterpret_cast<SetFn>(dlsym(RTLD_DEFAULT, "omp_set_max_active_levels"));
  if (!get || !set) GTEST_SKIP() << "no OpenMP runtime in the process (CHOLMOD built without it)";
  const SpMat A = chain_bilaplacian(300, 1e-3);
  std::vector<int> all(300), scratch(300, -1);
  for (int i = 0; i < 300; ++i) all[i] = i;
  auto check = [&] {
    const int before = get();
    set(3);
    bbw::detail::CholmodFactor f;
    const bool ok = f.factorize(bbw::detail::principal_submatrix(A, all, scratch));
    const int after = get();
    set(before);
    return ok && after == 3;
  };
  EXPECT_TRUE(check());
  bool in_thread = false;
  std::thread t([&] { in_thread = check(); });
  t.join();
  EXPECT_TRUE(in_thread);
}

// Inside a SerialOpenMpScope an OpenMP region (libgomp's GOMP_parallel, the entry CHOLMOD
// calls) runs its body once, on the calling thread, outside any team (omp_get_level() 0:
// no libgomp team of one and its futex wake); outside the scope the same call still reaches
// libgomp and runs a team of the threads asked for.
namespace {
struct RegionProbe {
  int (*level)() = nullptr;
  std::atomic<int> calls{0}, max_level{-1};
  std::thread::id thread;
  std::atomic<bool> other_thread{false};
};
void probe_body(void* data) {
  auto* p = static_cast<RegionProbe*>(data);
  ++p->calls;
  int l = p->level(), m = p->max_level.load();
  while (l > m && !p->max_level.compare_exchange_weak(m, l)) {
  }
  if (std::this_thread::get_id() != p->thread) p->other_thread = true;
}
}  // namespace

TEST(BoxQp, SerialScopeRunsOpenMpRegionsWithoutATeam) {
  using ParallelFn = void (*)(void (*)(void*), void*, unsigned, unsigned);
  auto parallel = reinterpret_cast<ParallelFn>(dlsym(RTLD_DEFAULT, "GOMP_parallel"));
  auto level = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "omp_get_level"));
  if (!parallel || !level || !dlsym(RTLD_NEXT, "GOMP_parallel"))
    GTEST_SKIP() << "no OpenMP runtime in the process (CHOLMOD built without it)";
  auto run = [&](bool serial) {
    auto p = std::make_unique<RegionProbe>();
    p->level = level;
    p->thread = std::this_thread::get_id();
    if (serial) {
      const bbw::detail::SerialOpenMpScope scope;
      parallel(probe_body, p.get(), 2, 0);
    } else {
      parallel(probe_body, p.get(), 2, 0);
    }
    return p;
  };
  const auto in = run(true);
  EXPECT_EQ(in->calls, 1);
  EXPECT_EQ(in->max_level, 0);
  EXPECT_FALSE(in->other_thread);
  const auto out = run(false);
  EXPECT_EQ(out->max_level, 1);  // inside libgomp's region
  EXPECT_GE(out->calls, 1);
  EXPECT_LE(out->calls, 2);
}

// Our supernodal kernel agrees with CHOLMOD's own solve (one right-hand side at a time) on
// a grid bilaplacian, whose factor has supernodes of all sizes, for every number of
// right-hand sides the kernel takes (each row width, full and padded) and one more, in
// the machine's best instruction set and in each one it has (an AVX-512 machine runs the
// AVX2 variant too).
TEST(BoxQp, SupernodalKernelMatchesCholmodSolve) {
  const SpMat A = grid_bilaplacian(40, 0.0);
  const int n = static_cast<int>(A.rows());
  const std::vector<int> perm = bbw::detail::fill_reducing_ordering(A);
  std::vector<int> scratch(n, -1);
  bbw::detail::CholmodFactor f;
  ASSERT_TRUE(f.factorize(bbw::detail::principal_submatrix(A, perm, scratch)));
  using Kernel = bbw::detail::SolveContext::Kernel;
  using bbw::detail::SolveIsa;
  bbw::detail::SolveContext reference(Kernel::cholmod);
  std::vector<std::pair<const char*, Kernel>> kernels = {{"automatic", Kernel::automatic}};
  if (bbw::detail::supernodal_solve_available(SolveIsa::avx2))
    kernels.emplace_back("avx2", Kernel::avx2);
  if (bbw::detail::supernodal_solve_available(SolveIsa::avx512))
    kernels.emplace_back("avx512", Kernel::avx512);
  for (const auto& [name, kernel] : kernels) {
    bbw::detail::SolveContext context(kernel);
    for (int k = 1; k <= bbw::detail::kMaxSolveWidth + (kernel == Kernel::automatic); ++k) {
      SCOPED_TRACE(std::string(name) + ", " + std::to_string(k) + " right-hand sides");
      const Eigen::MatrixXd R = Eigen::MatrixXd::Random(n, k);
      Eigen::MatrixXd X = R;
      f.solve(X, context);
      for (int c = 0; c < k; ++c) {
        Eigen::MatrixXd x = R.col(c);  // one column through CHOLMOD's solve
        f.solve(x, reference);
        EXPECT_LE((X.col(c) - x.col(0)).cwiseAbs().maxCoeff(), 1e-10 * x.cwiseAbs().maxCoeff());
      }
    }
  }
  // A named kernel does not fall back: past its width it refuses.
  if (kernels.size() > 1) {
    bbw::detail::SolveContext named(kernels[1].second);
    Eigen::MatrixXd X = Eigen::MatrixXd::Random(n, bbw::detail::kMaxSolveWidth + 1);
    EXPECT_THROW(f.solve(X, named), std::invalid_argument);
  }
}

// The exact phase's free blocks, taken from the permuted matrix without sorting, are the
// principal submatrices of A in the global pivot order, entry for entry.
TEST(BoxQp, OrderedSubmatrixOfThePermutedMatrixIsThePrincipalSubmatrix) {
  const SpMat A = chain_bilaplacian(200, 1e-3);
  std::vector<int> perm(200);
  for (int q = 0; q < 200; ++q) perm[q] = (q * 77) % 200;  // a scrambled order
  std::vector<int> scratch(200, -1);
  const bbw::detail::LowerCsc P = bbw::detail::principal_submatrix(A, perm, scratch);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<int> F, S;  // positions in perm, increasing; the vertices there
    for (int q = 0; q < 200; ++q)
      if (rng() % 3 != 0) {
        F.push_back(q);
        S.push_back(perm[q]);
      }
    const bbw::detail::LowerCsc a = bbw::detail::ordered_principal_submatrix(P, F, scratch);
    const bbw::detail::LowerCsc b = bbw::detail::principal_submatrix(A, S, scratch);
    EXPECT_EQ(a.n, b.n);
    EXPECT_EQ(a.p, b.p);
    EXPECT_EQ(a.i, b.i);
    EXPECT_EQ(a.x, b.x);
    EXPECT_TRUE(std::all_of(scratch.begin(), scratch.end(), [](int v) { return v == -1; }));
  }
}

TEST(BoxQp, ParallelForRethrowsAWorkersException) {
  std::atomic<int> ran{0};
  EXPECT_THROW(
      bbw::detail::parallel_for(100, 2,
                                [&](int j, int) {
                                  ++ran;
                                  if (j == 3) throw std::runtime_error("column 3");
                                  std::this_thread::sleep_for(std::chrono::milliseconds(1));
                                }),
      std::runtime_error);
  EXPECT_LT(ran.load(), 100);  // the others stopped taking work
}

TEST(BoxQp, ReportsMaxIterationsAndCancel) {
  const int n = 200;
  const SpMat A = chain_bilaplacian(n, 1e-6);
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, 1);
  for (int i = 0; i < n; ++i) R(i, 0) = std::sin(0.3 * i) * 1e-3;
  bbw::BoxQpOptions opt;
  opt.max_iter = 1;
  opt.admm_iterations = 0;
  opt.tol = 1e-14;
  const auto r1 = bbw::solve_box_qp(A, R, {}, opt);
  EXPECT_EQ(r1.columns[0].status, bbw::SolveStatus::max_iterations);
  EXPECT_GT(r1.columns[0].kkt, opt.tol);
  std::atomic<bool> cancel{true};
  opt.max_iter = 100;
  opt.cancel = &cancel;
  const auto r2 = bbw::solve_box_qp(A, R, {}, opt);
  EXPECT_EQ(r2.columns[0].status, bbw::SolveStatus::cancelled);
}

TEST(BoxQp, RejectsInconsistentSizes) {
  const SpMat A = chain_bilaplacian(10, 1.0);
  EXPECT_THROW((void)bbw::solve_box_qp(A, Eigen::MatrixXd::Zero(9, 1), {}, {}), std::exception);
}

}  // namespace
