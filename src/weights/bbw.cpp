// Bounded biharmonic weights: assemble Q = L M^-1 L, reduce to the free vertices, solve
// the per-handle box QPs (or the coupled one), certify, normalise.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <sstream>
#include <thread>

#include "bbw/error.hpp"
#include "bbw/fem.hpp"
#include "bbw/qp.hpp"
#include "bbw/weights.hpp"
#include "qp/cholmod_factor.hpp"
#include "qp/parallel.hpp"
#include "weights/coupled.hpp"
#include "weights/sparse_util.hpp"

namespace bbw {

namespace {
using detail::Clock;
using detail::seconds_since;

SolveStatus worst(SolveStatus a, SolveStatus b) {
  auto rank = [](SolveStatus s) {
    switch (s) {
      case SolveStatus::converged:
        return 0;
      case SolveStatus::max_iterations:
        return 1;
      case SolveStatus::numerical_failure:
        return 2;
      case SolveStatus::cancelled:
        return 3;
      case SolveStatus::time_limit:
        return 4;
    }
    return 4;
  };
  return rank(a) >= rank(b) ? a : b;
}

// Every connected component of the mesh must hold a constrained vertex, or Q is singular
// on it and its weights are undefined; unused vertices are rejected for the same reason.
void check_components(int nv, const Eigen::MatrixXi& T, const std::vector<char>& fixed) {
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::vector<char> used(nv, 0);
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (Eigen::Index c = 0; c < T.cols(); ++c) {
      used[T(t, c)] = 1;
      const int a = find(T(t, 0)), b = find(T(t, c));
      if (a != b) parent[a] = b;
    }
  for (int v = 0; v < nv; ++v)
    if (!used[v])
      throw InvalidInput("domain vertex " + std::to_string(v) +
                         " is used by no element: its weights would be undefined (remove "
                         "unreferenced vertices)");
  std::vector<char> has_fixed(nv, 0);
  for (int v = 0; v < nv; ++v)
    if (fixed[v]) has_fixed[find(v)] = 1;
  std::vector<int> size(nv, 0);
  for (int v = 0; v < nv; ++v) ++size[find(v)];
  int components = 0;
  for (int v = 0; v < nv; ++v) components += find(v) == v;
  for (int v = 0; v < nv; ++v) {
    const int r = find(v);
    if (!has_fixed[r])
      throw InvalidInput("a connected component of the domain (" + std::to_string(size[r]) +
                         " vertices, e.g. vertex " + std::to_string(v) + "; " +
                         std::to_string(components) +
                         " components in all) touches no handle: its weights would be undefined");
  }
}

// Runs `work` on a worker thread while this thread reports progress every 50 ms and
// watches the deadline (time_limit seconds after t_start; 0: none), setting `cancel` and
// `timed_out` when it passes.
template <class Work>
void with_progress(const ProgressFn& progress, double time_limit, Clock::time_point t_start,
                   std::atomic<int>& done, int total, std::atomic<bool>& cancel, bool& timed_out,
                   const char* stage, Work&& work) {
  if (!progress && time_limit <= 0.0) {
    work();
    return;
  }
  auto report = [&](double f) {
    if (progress && !progress(f, stage)) cancel = true;
    if (time_limit > 0.0 && seconds_since(t_start) > time_limit && !cancel) {
      timed_out = true;
      cancel = true;
    }
  };
  std::exception_ptr error;
  std::atomic<bool> finished{false};
  std::thread t([&] {
    try {
      work();
    } catch (...) {
      error = std::current_exception();
    }
    finished = true;
  });
  while (!finished) {
    report(total > 0 ? static_cast<double>(done) / total : 0.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  t.join();
  if (error) std::rethrow_exception(error);
  if (progress && !progress(1.0, stage)) cancel = true;
}

}  // namespace

const char* to_string(Normalize n) {
  switch (n) {
    case Normalize::divide:
      return "divide";
    case Normalize::none:
      return "none";
    case Normalize::constraint:
      return "constraint";
  }
  return "?";
}

Normalize parse_normalize(const std::string& s) {
  if (s == "divide") return Normalize::divide;
  if (s == "none") return Normalize::none;
  if (s == "constraint") return Normalize::constraint;
  throw Error("unknown normalisation '" + s + "' (expected divide, none or constraint)");
}

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::converged:
      return "converged";
    case SolveStatus::max_iterations:
      return "max_iterations";
    case SolveStatus::numerical_failure:
      return "numerical_failure";
    case SolveStatus::cancelled:
      return "cancelled";
    case SolveStatus::time_limit:
      return "time limit";
  }
  return "?";
}

double automatic_admm_rho_scale(int simplex_vertices, double free_vertices) {
  // In units of the diagonal the best penalty shrinks like h^2 ~ n^(-2/3) on tet meshes;
  // below 8,000 free vertices (and on triangles) the hand's calibration holds.
  constexpr double base = 3e-3, calibrated = 8000.0;
  if (simplex_vertices == 4 && free_vertices > calibrated)
    return base * std::pow(calibrated / free_vertices, 2.0 / 3.0);
  return base;
}

double automatic_admm_tol(int simplex_vertices, double accuracy) {
  // A looser accuracy needs a less exact prediction: the square root of its ratio to 1e-5
  // keeps the exact phase about as short (measured on the hand at 1e-3).
  const double base = simplex_vertices == 4 ? 1e-7 : 1e-5;
  return accuracy > 1e-5 ? base * std::sqrt(accuracy / 1e-5) : base;
}

bool BbwOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (!(tol >= 0.0) || !std::isfinite(tol))
    return fail("tol must be a non-negative number (0: no KKT criterion)");
  if (!(accuracy >= 0.0) || !std::isfinite(accuracy))
    return fail("accuracy must be a non-negative number (0: no error-bound criterion)");
  if (tol == 0.0 && accuracy == 0.0)
    return fail("accuracy and tol cannot both be 0 (the solve would have no stopping criterion)");
  if (max_iter < 1) return fail("max_iter must be at least 1");
  if (threads < 0) return fail("threads must be >= 0 (0: all hardware threads)");
  if (admm_iterations < 0) return fail("admm_iterations must be >= 0");
  if (local_rings < 0) return fail("local_rings must be >= 0");
  if (!(max_memory >= 0.0) || !std::isfinite(max_memory))
    return fail("max_memory must be >= 0 bytes (0: no limit)");
  if (!(time_limit >= 0.0) || !std::isfinite(time_limit))
    return fail("time_limit must be >= 0 seconds (0: none)");
  if (!(admm_tol >= 0.0) || !std::isfinite(admm_tol))
    return fail("admm_tol must be a non-negative number");
  if (!(admm_rho_scale >= 0.0) || !std::isfinite(admm_rho_scale))
    return fail("admm_rho_scale must be a non-negative number (0: automatic)");
  return true;
}

std::string BbwResult::brief_report() const {
  // A handle short of the accuracy either stopped short itself or, with divide, holds its
  // own bound but carries another's error through the sum: told apart.
  int iters = 0, failed = 0, carried = 0;
  for (const auto& h : handles) {
    iters = std::max(iters, h.iterations);
    if (h.status == SolveStatus::converged) continue;
    if (h.status == SolveStatus::max_iterations && h.error_bound <= raw_accuracy &&
        h.output_error_bound > h.error_bound)
      ++carried;
    else
      ++failed;
  }
  std::ostringstream os;
  os.precision(2);
  os << to_string(status) << ": " << W.cols() << " weights on " << W.rows()
     << " vertices, max error <= " << std::scientific << error_bound << " (certified), max KKT "
     << kkt << std::defaultfloat << ", max " << iters << " iterations";
  if (failed) os << ", " << failed << " not converged";
  if (carried)
    os << ", " << carried << " more above the accuracy through the others' errors (divide)";
  os.precision(3);
  os << ", " << timings.total << " s";
  return os.str();
}

bool BbwResult::usable() const {
  if (ok()) return true;
  return (status == SolveStatus::max_iterations || status == SolveStatus::time_limit) &&
         error_bound <= kUsableError;
}

std::string BbwResult::shortfall(double accuracy, double tol) const {
  if (ok()) return "";
  const char* why = status == SolveStatus::max_iterations ? "stopped at the iteration limit"
                    : status == SolveStatus::time_limit   ? "stopped at the time limit"
                    : status == SolveStatus::cancelled    ? "cancelled"
                                                          : "a factorisation failed";
  char buf[320];
  if (!std::isfinite(error_bound)) {
    std::snprintf(buf, sizeof buf, "no error bound could be certified for the weights (%s)", why);
  } else if (accuracy > 0.0 && error_bound > accuracy) {
    std::snprintf(buf, sizeof buf,
                  "the weights are certified to within %.2e of the exact ones, %.3gx the asked "
                  "%.2e (%s)",
                  error_bound, error_bound / accuracy, accuracy, why);
  } else {
    std::snprintf(buf, sizeof buf,
                  "the weights are certified to within %.2e of the exact ones, but their KKT "
                  "residual %.2e is above the asked %.2e (%s)",
                  error_bound, kkt, tol, why);
  }
  return buf;
}

double kkt_residual(const Eigen::SparseMatrix<double>& Q, const Eigen::VectorXd& w,
                    const std::vector<char>& fixed) {
  const Eigen::VectorXd g = Q * w;
  const Eigen::VectorXd e = gradient_rounding(Q, w, Eigen::VectorXd());
  double num = 0.0, den = 0.0;
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    if (fixed[i]) {
      den = std::max(den, std::abs(g[i]));
      continue;
    }
    double v = g[i];
    if (w[i] <= 0.0)
      v = std::min(v, 0.0);
    else if (w[i] >= 1.0)
      v = std::max(v, 0.0);
    num = std::max(num, std::abs(v) - e[i]);
  }
  return den > 0.0 ? num / den : num;
}

namespace detail {
Prepared prepare(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::VectorXi& b,
                 const Eigen::MatrixXd& bc) {
  const int nv = static_cast<int>(V.rows()), dim = static_cast<int>(V.cols());
  if (dim != 2 && dim != 3) throw InvalidInput("bbw: V must have 2 or 3 columns");
  if (T.cols() != dim + 1)
    throw InvalidInput("bbw: T must have " + std::to_string(dim + 1) + " columns in " +
                       std::to_string(dim) + "D");
  if (T.size() && (T.minCoeff() < 0 || T.maxCoeff() >= nv))
    throw InvalidInput("bbw: T references a vertex out of range");
  if (bc.rows() != b.size())
    throw InvalidInput("bbw: bc has " + std::to_string(bc.rows()) + " rows for " +
                       std::to_string(b.size()) + " constrained vertices");
  if (bc.cols() < 1) throw InvalidInput("bbw: no handles (bc has no columns)");
  if (!bc.allFinite()) throw InvalidInput("bbw: bc has a non-finite value");
  Prepared p;
  p.fixed.assign(nv, 0);
  for (Eigen::Index k = 0; k < b.size(); ++k) {
    if (b[k] < 0 || b[k] >= nv)
      throw InvalidInput("bbw: constrained vertex " + std::to_string(b[k]) + " out of range");
    if (p.fixed[b[k]])
      throw InvalidInput("bbw: vertex " + std::to_string(b[k]) + " is constrained twice in b");
    p.fixed[b[k]] = 1;
  }
  check_components(nv, T, p.fixed);
  const auto t0 = Clock::now();
  p.Q = bilaplacian(cotmatrix(V, T), massmatrix(V, T));
  p.fixed_ids.assign(b.data(), b.data() + b.size());
  for (int v = 0; v < nv; ++v)
    if (!p.fixed[v]) p.free_ids.push_back(v);
  p.blocks = detail::split_blocks(p.Q, p.free_ids, p.fixed_ids);
  p.seconds_assemble = seconds_since(t0);
  return p;
}
}  // namespace detail

UnconstrainedResult biharmonic_unconstrained(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                             const Eigen::VectorXi& b, const Eigen::MatrixXd& bc,
                                             int threads) {
  const detail::Prepared p = detail::prepare(V, T, b, bc);
  UnconstrainedResult res;
  res.seconds_assemble = p.seconds_assemble;
  res.threads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  const int old = detail::set_blas_threads(res.threads);
  const auto t0 = Clock::now();
  const Eigen::MatrixXd X = solve_unconstrained(p.blocks.Qff, -(p.blocks.Qfb * bc));
  res.seconds_solve = seconds_since(t0);
  if (old > 0) detail::set_blas_threads(old);
  res.W.resize(V.rows(), bc.cols());
  for (Eigen::Index q = 0; q < b.size(); ++q) res.W.row(b[q]) = bc.row(q);
  for (size_t q = 0; q < p.free_ids.size(); ++q) res.W.row(p.free_ids[q]) = X.row(q);
  return res;
}

namespace {

// Bounds of the normalised weights (docs/certificate.md): with e_j the raw bounds (0 at
// constrained vertices), E = sum_k e_k and s = sum_k w_k at a vertex,
//   |w_j / s - w*_j / s*| <= (e_j + (w_j / s) E) / (s - E)   when s > E,
// plus the rounding of the sum and the division. W #V by #W raw weights.
std::vector<double> divide_bounds(const Eigen::MatrixXd& W, const std::vector<HandleReport>& h,
                                  const std::vector<char>& fixed) {
  const int k = static_cast<int>(W.cols());
  double E = 0.0;
  for (int j = 0; j < k; ++j) E += h[j].error_bound;
  E *= 1.0 + 2.0 * k * std::numeric_limits<double>::epsilon();
  std::vector<double> out(k, 0.0);
  const double round = 2.0 * (k + 2) * std::numeric_limits<double>::epsilon();
  for (Eigen::Index v = 0; v < W.rows(); ++v) {
    const double s = W.row(v).sum();
    const double Ev = fixed[v] ? 0.0 : E;
    for (int j = 0; j < k; ++j) {
      const double ej = fixed[v] ? 0.0 : h[j].error_bound;
      const double q = s > 0.0 ? W(v, j) / s : 0.0;
      const double bound = s > Ev ? (ej + q * Ev) / (s - Ev) * (1.0 + round) + round * q : INFINITY;
      out[j] = std::max(out[j], bound);
    }
  }
  return out;
}

}  // namespace

BbwResult bbw(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::VectorXi& b,
              const Eigen::MatrixXd& bc, const BbwOptions& opt) {
  const auto t_start = Clock::now();
  std::string why;
  if (!opt.is_valid(&why)) throw InvalidInput("bbw options: " + why);
  const detail::Prepared p = detail::prepare(V, T, b, bc);
  const int nv = static_cast<int>(V.rows());
  const Eigen::SparseMatrix<double>& Q = p.Q;
  const detail::Blocks& blocks = p.blocks;
  const std::vector<int>&free_ids = p.free_ids, &fixed_ids = p.fixed_ids;
  const std::vector<char>& fixed = p.fixed;
  BbwResult res;
  res.timings.assemble = p.seconds_assemble;
  const int k = static_cast<int>(bc.cols());
  auto t0 = Clock::now();

  std::atomic<bool> cancel{false};
  bool timed_out = false;
  std::atomic<int> done{0};
  // The solver may allocate what the limit leaves beside Q, its blocks, R and W.
  double solver_memory = 0.0;
  if (opt.max_memory > 0.0) {
    const double nnz = Q.nonZeros() + blocks.Qff.nonZeros() + blocks.Qfb.nonZeros() +
                       blocks.Qbf.nonZeros() + blocks.Qbb.nonZeros();
    const double held = nnz * (sizeof(double) + sizeof(int)) + 2.0 * nv * k * sizeof(double);
    check_memory(held, opt.max_memory, "holding the operators and weights");
    solver_memory = opt.max_memory - held;
  }
  res.W.resize(nv, k);
  for (Eigen::Index q = 0; q < b.size(); ++q) res.W.row(b[q]) = bc.row(q);

  if (opt.normalize == Normalize::constraint) {
    detail::CoupledResult cr;
    with_progress(
        opt.progress, opt.time_limit, t_start, done, 1, cancel, timed_out, "coupled QP", [&] {
          cr =
              detail::solve_coupled(Q, blocks, free_ids, fixed_ids, bc, opt, solver_memory, cancel);
        });
    for (size_t q = 0; q < free_ids.size(); ++q) res.W.row(free_ids[q]) = cr.X.row(q);
    res.handles = {cr.report};
    res.status = cr.report.status;
    res.kkt = cr.report.kkt;
    res.error_bound = cr.report.output_error_bound;
    res.lambda_min_bound = cr.lambda_min_bound;
    res.threads = cr.threads;
    res.timings.analyse = cr.seconds_analyse;
    res.memory_estimate = cr.memory_estimate;
  } else {
    BoxQpOptions qo;
    qo.tol = opt.tol;
    qo.accuracy = opt.accuracy;
    qo.max_iter = opt.max_iter;
    qo.threads = opt.threads;
    qo.admm_iterations = opt.admm_iterations;
    const int corners = static_cast<int>(T.cols());
    qo.admm_rho_scale =
        opt.admm_rho_scale > 0.0
            ? opt.admm_rho_scale
            : automatic_admm_rho_scale(corners, static_cast<double>(free_ids.size()));
    qo.local_rings = opt.local_rings;
    qo.admm_tol = opt.admm_tol > 0.0 ? opt.admm_tol : automatic_admm_tol(corners, opt.accuracy);
    // Certificate steps (up to 5 factorisations a handle) only where a handle's bound is
    // above what was asked, unless tight bounds are asked for.
    if (!opt.tight_bounds) qo.tighten_above = std::max(qo.tighten_above, opt.accuracy);
    qo.admm_parallel_columns = opt.admm_layout == BbwOptions::AdmmLayout::thread_groups;
    qo.cancel = &cancel;
    qo.columns_done = &done;
    qo.max_memory = solver_memory;
    KktScale scale{blocks.Qbf, blocks.Qbb * bc, bc};
    const Eigen::MatrixXd R = -(blocks.Qfb * bc);
    // `accuracy` bounds the weights returned. For divide their bound is about (1 + #W)
    // times the raw ones (each normalised weight carries every handle's error through the
    // sum), so the raw solves aim that much lower, and go further from where they stopped
    // (a few more exact steps, no new prediction) while the normalised bound is still above.
    const bool divide = opt.normalize == Normalize::divide && opt.accuracy > 0.0;
    if (divide) qo.accuracy = 0.9 * opt.accuracy / (1.0 + k);
    BoxQpResult qr;
    with_progress(
        opt.progress, opt.time_limit, t_start, done, k, cancel, timed_out, "weights", [&] {
          qr = solve_box_qp(blocks.Qff, R, scale, qo);
          for (int round = 0; divide && round < 2 && !cancel; ++round) {
            Eigen::MatrixXd W = res.W;
            for (size_t q = 0; q < free_ids.size(); ++q) W.row(free_ids[q]) = qr.X.row(q);
            const std::vector<double> out = divide_bounds(W, qr.columns, fixed);
            const double worst_out = *std::max_element(out.begin(), out.end());
            bool all_converged = true;
            for (const HandleReport& h : qr.columns)
              all_converged = all_converged && h.status == SolveStatus::converged;
            if (!(worst_out > opt.accuracy) || !all_converged) break;
            BoxQpOptions more = qo;
            more.accuracy *= std::isfinite(worst_out) ? 0.8 * opt.accuracy / worst_out : 0.1;
            more.columns_done = nullptr;
            qo.accuracy = more.accuracy;
            BoxQpResult next = solve_box_qp(blocks.Qff, R, scale, more, qr.X);
            for (int j = 0; j < k; ++j) {
              next.columns[j].iterations += qr.columns[j].iterations;
              next.columns[j].local_iterations += qr.columns[j].local_iterations;
              next.columns[j].seconds += qr.columns[j].seconds;
            }
            next.seconds_analyse += qr.seconds_analyse;
            next.seconds_certify += qr.seconds_certify;
            next.seconds_warm += qr.seconds_warm;
            next.seconds_active_set += qr.seconds_active_set;
            next.admm_iterations = qr.admm_iterations;
            qr = std::move(next);
          }
        });
    res.raw_accuracy = qo.accuracy;
    for (size_t q = 0; q < free_ids.size(); ++q) res.W.row(free_ids[q]) = qr.X.row(q);
    res.handles = qr.columns;
    res.lambda_min_bound = qr.lambda_min_bound;
    res.timings.certify = qr.seconds_certify;
    res.threads = qr.threads;
    res.timings.analyse = qr.seconds_analyse;
    res.timings.warm_start = qr.seconds_warm;
    res.admm_iterations = qr.admm_iterations;
    if (qo.admm_iterations > 0) {
      res.admm_rho_scale = qo.admm_rho_scale;
      res.admm_tol = qo.admm_tol;
    }
    res.memory_estimate = qr.memory_estimate;
    res.timings.active_set = qr.seconds_active_set;
    // Certify on the assembled weights with the definition's formula (independent of the
    // solver's internal bookkeeping).
    for (int j = 0; j < k; ++j) {
      res.handles[j].kkt = kkt_residual(Q, res.W.col(j), fixed);
      SolveStatus s = res.handles[j].status;
      if (s == SolveStatus::converged &&
          ((opt.tol > 0.0 && res.handles[j].kkt > opt.tol) ||
           (opt.accuracy > 0.0 && !(res.handles[j].error_bound <= qo.accuracy))))
        s = SolveStatus::max_iterations;
      res.handles[j].status = s;
      res.status = worst(res.status, s);
      res.kkt = std::max(res.kkt, res.handles[j].kkt);
    }
    if (opt.normalize == Normalize::divide) {
      const std::vector<double> out = divide_bounds(res.W, res.handles, fixed);
      for (int j = 0; j < k; ++j) {
        res.handles[j].output_error_bound = out[j];
        if (opt.accuracy > 0.0 && !(out[j] <= opt.accuracy) &&
            res.handles[j].status == SolveStatus::converged) {
          res.handles[j].status = SolveStatus::max_iterations;
          res.status = worst(res.status, SolveStatus::max_iterations);
        }
      }
      for (int v = 0; v < nv; ++v) {
        const double s = res.W.row(v).sum();
        if (!(s > 0.0)) {
          res.status = worst(res.status, SolveStatus::numerical_failure);
          continue;
        }
        res.W.row(v) /= s;
      }
    }
  }
  if (opt.normalize != Normalize::constraint) {
    res.error_bound = 0.0;
    for (const HandleReport& h : res.handles)
      res.error_bound = std::max(res.error_bound, h.output_error_bound);
  }
  res.timings.solve = seconds_since(t0) - res.timings.analyse;
  if (cancel)
    res.status = worst(res.status, timed_out ? SolveStatus::time_limit : SolveStatus::cancelled);
  for (int v = 0; v < nv; ++v)
    res.partition_error = std::max(res.partition_error, std::abs(res.W.row(v).sum() - 1.0));
  res.timings.total = seconds_since(t_start);
  return res;
}

}  // namespace bbw
