// Box-constrained QP: primal-dual active set (Hintermueller, Ito, Kunisch 2002), one
// exact solve on the current free set per iteration, stopped by the KKT certificate.
// The free set is factorised with the global fill-reducing ordering restricted to it, so
// no iteration pays for a new ordering. Optional ADMM warm start shares one
// factorisation of A + rho I across all columns (see ../shared/docs/SOLVER-NOTES.md).
#include "bbw/qp.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_set>

#include "bbw/error.hpp"
#include "qp/certify.hpp"
#include "qp/cholmod_factor.hpp"
#include "qp/parallel.hpp"
#include "qp/supernodal_solve.hpp"

namespace bbw {

namespace {

using detail::Clock;
using detail::seconds_since;

enum : char { kFree = 0, kLower = 1, kUpper = 2 };

// g = A x - r and e, the bound on the rounding error of each g_i (gradient_rounding), in
// one pass over the columns of A that x does not zero.
void gradient_and_rounding(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                           const Eigen::VectorXd& r, Eigen::VectorXd& g, Eigen::VectorXd& e) {
  g.setZero(A.rows());
  e.setZero(A.rows());
  for (int c = 0; c < A.outerSize(); ++c) {
    const double xv = x[c];
    if (xv == 0.0) continue;
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, c); it; ++it) {
      const double t = it.value() * xv;
      g[it.row()] += t;
      e[it.row()] += std::abs(t);
    }
  }
  if (r.size() == g.size()) {
    g -= r;
    e += r.cwiseAbs();
  }
  e *= 64.0 * std::numeric_limits<double>::epsilon();
}

// Max projected-gradient term, each less its rounding bound e_i.
double projected_norm(const Eigen::VectorXd& x, const Eigen::VectorXd& g,
                      const Eigen::VectorXd& e) {
  double m = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    double v;
    if (x[i] <= 0.0)
      v = std::min(g[i], 0.0);
    else if (x[i] >= 1.0)
      v = std::max(g[i], 0.0);
    else
      v = g[i];
    m = std::max(m, std::abs(v) - e[i]);
  }
  return m;
}

struct Problem {
  const Eigen::SparseMatrix<double>& A;
  const Eigen::VectorXd& diag;    // diagonal of A
  const std::vector<int>& perm;   // the global ordering: perm[q] is the q-th pivot
  const detail::LowerCsc& Aperm;  // lower triangle of A(perm, perm)
  const KktScale& scale;
  const detail::Certifier& cert;
};

// Certified bound on max_i |x_i - x*_i| for column j at the feasible x (docs/certificate.md).
double error_bound_at(const Problem& P, int j, const Eigen::VectorXd& r, const Eigen::VectorXd& x,
                      detail::SolveContext& context) {
  Eigen::VectorXd g, err;
  const bool exact = P.scale.c.cols() > j && P.scale.S.rows() > 0;
  detail::accurate_gradient(P.A, x, &r, exact ? &P.scale.S : nullptr,
                            exact ? P.scale.c.col(j).data() : nullptr, g, err);
  return P.cert.max_bound(P.cert.energy_bound(detail::projected_gradient(x, g), err, context));
}

// Denominator of column j's relative residual at x.
double scale_at(const KktScale& s, int j, const Eigen::VectorXd& x) {
  if (s.S.rows() == 0) return 1.0;
  const double m = (s.S * x + s.s0.col(j)).cwiseAbs().maxCoeff();
  return m > 0.0 ? m : 1.0;
}

// Marks, in `mark`, the vertices within `rings` steps of `seeds` in the graph of A.
// Returns the number marked.
int mark_rings(const Eigen::SparseMatrix<double>& A, const std::vector<int>& seeds, int rings,
               std::vector<char>& mark, std::vector<int>& front, std::vector<int>& next) {
  int count = 0;
  front.clear();
  for (int i : seeds)
    if (!mark[i]) {
      mark[i] = 1;
      front.push_back(i);
      ++count;
    }
  for (int r = 0; r < rings && !front.empty(); ++r) {
    next.clear();
    for (int c : front)
      for (Eigen::SparseMatrix<double>::InnerIterator e(A, c); e; ++e)
        if (!mark[e.row()]) {
          mark[e.row()] = 1;
          next.push_back(static_cast<int>(e.row()));
          ++count;
        }
    front.swap(next);
  }
  return count;
}

// One column: primal-dual active set from the initial state, to the KKT tolerance.
// Each iteration solves exactly on a free set: the whole free set (a global step), or,
// when the labels change only in a small region, the free vertices of that region and a
// few rings around it with every other value held (a local step: a small factorisation;
// PDAS moves the free boundary about a ring an iteration, so most iterations only touch a
// band). A global step follows when a local one leaves nothing to relabel, or leaves more
// held values off their equations than labels change.
HandleReport solve_column(const Problem& P, int j, const Eigen::VectorXd& r,
                          std::vector<char> state, Eigen::Ref<Eigen::VectorXd> x_out,
                          const BoxQpOptions& opt, detail::CholmodFactor& factor,
                          std::vector<int>& scratch, detail::SolveContext& context) {
  const auto t0 = Clock::now();
  const Eigen::SparseMatrix<double>& A = P.A;
  const int n = static_cast<int>(A.rows());
  HandleReport rep;
  Eigen::VectorXd x(n), g(n), xc(n), rounding(n);
  std::vector<int> free_list, free_pos;
  std::unordered_set<std::uint64_t> seen;
  int change_limit = n;  // shrinks when the iteration cycles
  double best_kkt = INFINITY, best_bound = INFINITY;
  Eigen::VectorXd best = x_out;
  // The KKT level the local-step and small-change thresholds use: tol, or when only the
  // accuracy is asked for, the residual at which the last iterate's bound would have been
  // the accuracy (bound and residual scale together between iterations).
  double tol = opt.tol > 0.0 ? opt.tol : 1e-8;
  // Local steps: the region (in_region), its free vertices (in_solve), BFS work lists.
  std::vector<char> in_region(n, 0), in_solve(n, 0);
  std::vector<int> seeds, front, next;
  bool local = false;
  const int rings = opt.local_rings;
  // One exact step: solve on the free set (of the region, in a local step) with every
  // other value held. False when the factorisation fails.
  auto exact_step = [&]() -> bool {
    // Free set in the global pivot order: the restriction of a good ordering of A is a
    // good ordering of its principal submatrix, taken from the permuted A without a sort.
    free_list.clear();
    free_pos.clear();
    for (int q = 0; q < n; ++q) {
      const int v = P.perm[q];
      if (state[v] == kFree && (!local || in_region[v])) {
        free_pos.push_back(q);
        free_list.push_back(v);
      }
    }
    // Held values: the bounds of the labelled vertices in the solve's region and, in a
    // local step, the last clipped iterate outside it (where the labels did not change,
    // so every value there is in [0, 1] and agrees with its label).
    for (int i = 0; i < n; ++i)
      if (!local || in_region[i]) x[i] = state[i] == kUpper ? 1.0 : 0.0;
    rep.local_iterations += local;
    if (!free_list.empty()) {
      // rhs = r_F - A_{F,H} x_H over the held vertices H (the zeros skipped).
      Eigen::MatrixXd rhs(free_list.size(), 1);
      for (int v : free_list) in_solve[v] = 1;
      for (size_t k = 0; k < free_list.size(); ++k) {
        const int v = free_list[k];
        double s = r[v];
        for (Eigen::SparseMatrix<double>::InnerIterator e(A, v); e; ++e)
          if (!in_solve[e.row()]) s -= e.value() * x[e.row()];
        rhs(k, 0) = s;
      }
      for (int v : free_list) in_solve[v] = 0;
      detail::LowerCsc sub = detail::ordered_principal_submatrix(P.Aperm, free_pos, scratch);
      if (!factor.factorize(sub)) return false;
      factor.solve(rhs);
      for (size_t k = 0; k < free_list.size(); ++k) x[free_list[k]] = rhs(k, 0);
    }
    return true;
  };
  rep.status = SolveStatus::max_iterations;
  // Pass 0 solves nothing: it certifies the start itself (x_out, the labelled values at
  // their bounds). After ADMM that start is a few dozen violated equations from the
  // answer (hand: 2-24 a handle), so the first step can be a local one around them,
  // relabelled from the start, instead of a factorisation of the whole free set.
  for (int it = 0; it <= opt.max_iter; ++it) {
    if (opt.cancel && opt.cancel->load()) {
      rep.status = SolveStatus::cancelled;
      break;
    }
    const bool start = it == 0;
    if (start) {
      for (int i = 0; i < n; ++i)
        x[i] = state[i] == kFree ? std::clamp(x_out[i], 0.0, 1.0) : state[i] == kUpper ? 1.0 : 0.0;
    } else {
      rep.iterations = it;
      if (!exact_step()) {
        rep.status = SolveStatus::numerical_failure;
        break;
      }
    }
    // Certificate on the iterate clipped to the box: the answer we would return.
    xc = x.cwiseMax(0.0).cwiseMin(1.0);
    gradient_and_rounding(A, xc, r, g, rounding);
    const double denom = scale_at(P.scale, j, xc);
    const double kkt = projected_norm(xc, g, rounding) / denom;
    const bool kkt_ok = opt.tol <= 0.0 || kkt <= opt.tol;
    double bound = INFINITY;
    // The bound costs two compensated products and a solve with the full factor, and scales
    // with the KKT residual between iterations: it is computed at the start, once the
    // residual is within 10x of where the last bound puts the accuracy, and every fourth
    // iteration (so the best iterate stays known).
    const bool want_bound =
        start || !(best_bound < INFINITY) || kkt <= 10.0 * tol || it % 4 == 0 || it == opt.max_iter;
    if (opt.accuracy > 0.0 && want_bound) {
      bound = error_bound_at(P, j, r, xc, context);
      if (opt.tol <= 0.0 && std::isfinite(bound) && bound > 0.0 && kkt > 0.0)
        tol = std::clamp(kkt * opt.accuracy / bound, 1e-16, 1e-2);
      if (bound < best_bound || (bound == best_bound && kkt < best_kkt)) {
        best_bound = bound;
        best_kkt = kkt;
        best = xc;
      }
    } else if (opt.accuracy <= 0.0 && kkt < best_kkt) {
      best_kkt = kkt;
      best = xc;
    }
    if (kkt_ok && (opt.accuracy <= 0.0 || bound <= opt.accuracy)) {
      if (opt.accuracy > 0.0 && opt.tol > 0.0) {  // both on: the best is this iterate
        best_bound = bound;
        best_kkt = kkt;
        best = xc;
      }
      rep.status = SolveStatus::converged;
      break;
    }
    // Active-set update from the unclipped iterate and its gradient: g plus the columns
    // that clipping changed.
    for (int c = 0; c < n; ++c)
      if (const double d = x[c] - xc[c]; d != 0.0)
        for (Eigen::SparseMatrix<double>::InnerIterator e(A, c); e; ++e)
          g[e.row()] += e.value() * d;
    struct Change {
      int i;
      char to;
      double violation;
    };
    std::vector<Change> changes;
    seeds.clear();
    for (int i = 0; i < n; ++i) {
      switch (state[i]) {
        case kFree:
          if (x[i] < 0.0)
            changes.push_back({i, kLower, -x[i] * P.diag[i]});
          else if (x[i] > 1.0)
            changes.push_back({i, kUpper, (x[i] - 1.0) * P.diag[i]});
          else if (std::abs(g[i]) - rounding[i] > tol * denom)
            seeds.push_back(i);  // off its equation: values held by a local step
          break;
        case kLower:
          if (g[i] < 0.0) changes.push_back({i, kFree, -g[i]});
          break;
        case kUpper:
          if (g[i] > 0.0) changes.push_back({i, kFree, g[i]});
          break;
      }
    }
    // Changes too small to move the residual wait while larger ones exist: thousands of
    // flips of weights below 1e-10 an iteration on the armadillo, which would only widen
    // the local regions.
    if (opt.small_change > 0.0) {
      const double floor = opt.small_change * tol * denom;
      auto small = [&](const Change& c) { return c.violation < floor; };
      if (!std::all_of(changes.begin(), changes.end(), small))
        changes.erase(std::remove_if(changes.begin(), changes.end(), small), changes.end());
    }
    if (start) {
      // A local first step when the start's violations lie in a small region; otherwise
      // a global one on the start's labels as they are.
      local = false;
      if (rings > 0) {
        for (const Change& c : changes) seeds.push_back(c.i);
        const int m = mark_rings(A, seeds, rings, in_region, front, next);
        const int n_free = static_cast<int>(std::count(state.begin(), state.end(), kFree));
        local = m < opt.local_fraction * n_free;
      }
      if (local) {
        for (const Change& c : changes) state[c.i] = c.to;
        x = xc;
      }
      continue;
    }
    if (changes.empty()) {
      if (!local) break;  // PDAS fixed point without the tolerance: rounding
      local = false;      // the held values are off their equations: a global step
      continue;
    }
    if (static_cast<int>(changes.size()) > change_limit) {
      std::nth_element(changes.begin(), changes.begin() + change_limit, changes.end(),
                       [](const Change& a, const Change& b) { return a.violation > b.violation; });
      changes.resize(change_limit);
    }
    for (const Change& c : changes) state[c.i] = c.to;
    // Anti-cycling: a state seen before means the full PDAS step is cycling; from then on
    // take only the largest violations, halving the budget each time it happens again.
    if (!seen.insert(detail::hash_labels(state)).second)
      change_limit = std::max(1, std::min(change_limit, static_cast<int>(changes.size())) / 2);
    // Next step local when the changes and the equations they leave off lie in a region
    // (with `rings` rings around them) that is a small part of the free set, and global
    // when the held values are off their equations at more vertices than there are label
    // changes: local steps then only move that residual about (seen on the armadillo: 150
    // local steps of one change each, the residual flat at 2e-6).
    const bool held_off = seeds.size() > changes.size();
    local = false;
    if (rings > 0 && !held_off) {
      std::fill(in_region.begin(), in_region.end(), 0);
      for (const Change& c : changes) seeds.push_back(c.i);
      const int m = mark_rings(A, seeds, rings, in_region, front, next);
      const int n_free = static_cast<int>(std::count(state.begin(), state.end(), kFree));
      local = m < opt.local_fraction * n_free;
      if (local) x = xc;
    }
  }
  if (!std::isfinite(best_bound)) best_bound = error_bound_at(P, j, r, best, context);
  // Certificate steps (docs/certificate.md): for any feasible x', |best - x*| <= |best - x'|
  // + B(x'), nearly |best - x*| itself once x' is much closer to x* than best is. x' is an
  // exact step from best on the labels its gradient gives (free inside the box and where the
  // gradient pulls off a bound: PDAS's next iterate, solved on the whole free set); the
  // further steps are PDAS's from there. Only the bound changes: best is returned.
  if (opt.tighten_steps > 0 && best_bound > opt.tighten_above && std::isfinite(best_bound) &&
      rep.status != SolveStatus::cancelled && rep.status != SolveStatus::numerical_failure) {
    constexpr double u = std::numeric_limits<double>::epsilon() / 2.0;
    local = false;
    gradient_and_rounding(A, best, r, g, rounding);
    for (int i = 0; i < n; ++i)
      state[i] = best[i] > 0.0 && best[i] < 1.0 ? kFree
                 : best[i] <= 0.0               ? (g[i] < 0.0 ? kFree : kLower)
                                                : (g[i] > 0.0 ? kFree : kUpper);
    for (int step = 0; step < opt.tighten_steps; ++step) {
      if (step > 0) {  // PDAS's labels from the last (unclipped) step and its gradient
        gradient_and_rounding(A, x, r, g, rounding);
        for (int i = 0; i < n; ++i) {
          if (state[i] == kFree)
            state[i] = x[i] < 0.0 ? kLower : x[i] > 1.0 ? kUpper : kFree;
          else if ((state[i] == kLower && g[i] < 0.0) || (state[i] == kUpper && g[i] > 0.0))
            state[i] = kFree;
        }
      }
      if (!exact_step()) break;
      xc = x.cwiseMax(0.0).cwiseMin(1.0);
      const double bz = error_bound_at(P, j, r, xc, context);
      // Each difference is rounded once: |fl(a - b)| (1 + u) >= |a - b|.
      const double d = (best - xc).cwiseAbs().maxCoeff() * (1.0 + 2.0 * u);
      const double t = (d + bz) * (1.0 + 2.0 * u);
      best_bound = std::min(best_bound, t);
      ++rep.certificate_steps;
      if (bz <= 0.25 * d) break;  // another step could take at most a fifth off
    }
  }
  x_out = best;
  rep.kkt = best_kkt;
  rep.error_bound = best_bound;
  rep.output_error_bound = rep.error_bound;
  for (int i = 0; i < n; ++i) {
    rep.at_lower += best[i] == 0.0;
    rep.at_upper += best[i] == 1.0;
  }
  rep.seconds = seconds_since(t0);
  return rep;
}

// ADMM for the box QP on columns of the permuted problem, sharing the factor of
// A + rho I. Written as its fixed-point map on v = xh + u (z = P(v) the projection on
// the box, u = v - P(v) the scaled dual, alpha the over-relaxation):
//   x = (A + rho I)^-1 (r + rho (2 P(v) - v)),   v <- v + alpha (x - P(v)),
// accelerated per column by Anderson (type II, memory mem) with a restart when a step
// makes the residual grow (Zhang, O'Donoghue, Boyd 2020). A column stops once
// max |x - P(v)| <= tol or after max_iterations, so the solves carry only the slow ones.
struct AdmmSetup {
  const detail::CholmodFactor& factor;  // of A + rho I, permuted
  Eigen::MatrixXd Rp;                   // right-hand sides, permuted (n by k)
  double rho;
  double tol;
  int max_iterations;
  int mem;
  std::atomic<bool>* cancel;
  bool planned;  // the factor has a team plan: every batch of up to kMaxSolveWidth solves by it
};

// One column's ADMM state: the Anderson history dF, dG and its Gram matrix H = dF^T dF
// (updated one row and column a step), the last F and G, the iterations run. Held per
// column, not per loop, so any worker can carry any column.
struct AdmmColumn {
  Eigen::MatrixXd dF, dG, H;
  Eigen::VectorXd prevF, prevG;
  int hist = 0, its = 0;
  double best = INFINITY;
};

// A batch's work arrays (x, p and the planned solve's rows), grown to the widest batch
// carried, and a worker's own vectors F, G.
struct AdmmWork {
  Eigen::MatrixXd x, p;
  detail::TeamSolveState rows;
  Eigen::VectorXd F, G;
};

// Two workers carrying one batch: its work arrays, and what member 0 tells member 1.
struct AdmmTeam {
  std::barrier<> barrier{2};
  AdmmWork work;
  std::vector<char> finished;  // by slot of the batch: the column left ADMM this step
  // Member 0's decisions to go on, alternating between two flags: a member reads the last
  // one after the barrier, when member 0 may already have written the next.
  std::atomic<bool> go[2] = {false, false};
  long decisions[2] = {0, 0};  // decisions each member has taken part in
};

// Up to `steps` ADMM iterations on the columns `cols` of V (n by k), all solved together.
// Columns that converge, reach the cap, or see a cancellation move from `cols` to `done`.
// With a team, both members call this with the same cols (member 0 alone changes it and
// `done`): each carries every other column's updates and its share of the solve.
void admm_steps_body(const AdmmSetup& s, std::vector<int>& cols, std::vector<int>& done,
                     Eigen::MatrixXd& V, std::vector<AdmmColumn>& state, AdmmWork& own,
                     detail::SolveContext& context, int steps, AdmmTeam* team, int member) {
  const double alpha = 1.6;
  const Eigen::Index n = V.rows();
  const int mem = s.mem, members = team ? 2 : 1;
  AdmmWork& w = team ? team->work : own;  // x, p (and the solve's rows) of the batch
  auto sync = [&] {
    if (team) team->barrier.arrive_and_wait();
  };
  if (member == 0) {
    if (w.x.cols() < static_cast<Eigen::Index>(cols.size())) {
      w.x.resize(n, static_cast<Eigen::Index>(cols.size()));
      w.p.resize(n, static_cast<Eigen::Index>(cols.size()));
    }
    if (s.planned && !w.rows.Y) s.factor.reserve_team_solve(w.rows);
    if (team) team->finished.assign(cols.size(), 0);
  }
  std::vector<int> still;
  for (int step = 0;; ++step) {
    // Member 0 decides whether the batch goes on, so both members stop together.
    bool go = false;
    if (member == 0) go = step < steps && !cols.empty() && !(s.cancel && s.cancel->load());
    if (team) {
      const int flag = static_cast<int>(team->decisions[member]++ & 1);
      if (member == 0) team->go[flag] = go;
      sync();
      go = team->go[flag];
    }
    if (!go) break;
    const int ka = static_cast<int>(cols.size());
    for (int a = member; a < ka; a += members) {
      const int j = cols[a];
      w.p.col(a) = V.col(j).cwiseMax(0.0).cwiseMin(1.0);
      w.x.col(a) = s.Rp.col(j) + s.rho * (2.0 * w.p.col(a) - V.col(j));
    }
    if (s.planned && ka <= detail::kMaxSolveWidth) {
      sync();
      s.factor.team_solve(w.x.leftCols(ka), w.rows, member, members,
                          team ? &team->barrier : nullptr);
    } else {
      s.factor.solve(w.x.leftCols(ka), context);  // never in a team (see AdmmSchedule)
    }
    for (int a = member; a < ka; a += members) {
      const int j = cols[a];
      AdmmColumn& c = state[j];
      bool finished = false;
      ++c.its;
      own.F = alpha * (w.x.col(a) - w.p.col(a));              // T(v) - v
      own.G = V.col(j) + own.F;                               // T(v)
      const double fn = own.F.cwiseAbs().maxCoeff() / alpha;  // = |x - P(v)|_inf
      if (fn <= s.tol) {
        finished = true;
      } else {
        if (fn > 2.0 * c.best) c.hist = 0;  // the accelerated step went wrong: restart
        c.best = std::min(c.best, fn);
        if (c.hist == 0 || mem == 0) {
          V.col(j) = own.G;
        } else {
          const int m = std::min(c.hist, mem);
          const int slot = (c.hist - 1) % mem;
          c.dF.col(slot) = own.F - c.prevF;
          c.dG.col(slot) = own.G - c.prevG;
          for (int t = 0; t < m; ++t) c.H(slot, t) = c.H(t, slot) = c.dF.col(slot).dot(c.dF.col(t));
          Eigen::MatrixXd Hm = c.H.topLeftCorner(m, m);
          Hm.diagonal().array() += 1e-12 * Hm.diagonal().maxCoeff() + 1e-300;
          const Eigen::VectorXd gamma = Hm.ldlt().solve(c.dF.leftCols(m).transpose() * own.F);
          V.col(j) = own.G - c.dG.leftCols(m) * gamma;
        }
        c.prevF = own.F;
        c.prevG = own.G;
        ++c.hist;
        finished = c.its >= s.max_iterations;
      }
      if (team)
        team->finished[a] = finished;
      else if (finished)
        done.push_back(j);
      else
        still.push_back(j);
    }
    if (team) {
      sync();
      if (member == 0) {
        for (int a = 0; a < ka; ++a) (team->finished[a] ? done : still).push_back(cols[a]);
        std::fill(team->finished.begin(), team->finished.end(), 0);
      }
    }
    if (member == 0) {
      cols.swap(still);
      still.clear();
    }
  }
  if (member == 0 && s.cancel && s.cancel->load()) {
    done.insert(done.end(), cols.begin(), cols.end());
    cols.clear();
  }
}

void admm_steps(const AdmmSetup& s, std::vector<int>& cols, std::vector<int>& done,
                Eigen::MatrixXd& V, std::vector<AdmmColumn>& state, AdmmWork& own,
                detail::SolveContext& context, int steps, AdmmTeam* team = nullptr,
                int member = 0) {
  if (!team) return admm_steps_body(s, cols, done, V, state, own, context, steps, nullptr, 0);
  try {
    admm_steps_body(s, cols, done, V, state, own, context, steps, team, member);
  } catch (...) {
    // The other member must not wait for this one: it stops at its next step (member 0
    // stopping tells member 1 so; member 1 stopping leaves member 0 its bounded steps).
    if (member == 0) team->go[0] = team->go[1] = false;
    team->barrier.arrive_and_drop();
    throw;
  }
}

// ADMM steps a batch takes before the batches are formed again.
constexpr int kAdmmSteps = 16;

// Work for the workers of the ADMM-then-exact solve: batches of columns still in ADMM
// (re-formed after every few steps, so the columns left late are carried by one worker
// in one solve while the others start the exact phase of those that are done) and columns
// waiting for their exact phase.
class AdmmSchedule {
 public:
  // team: two workers may carry one batch together (AdmmTeam), where two batches would
  // otherwise be formed: one solve of all the columns reads the factor once, two read it
  // twice.
  AdmmSchedule(int k, int threads, bool one_batch, bool team)
      : threads_(threads), one_batch_(one_batch), team_(team && threads == 2 && !one_batch) {
    for (int j = 0; j < k; ++j) waiting_.push_back(j);
    live_ = k;
  }
  enum class Task { admm, team_lead, team_join, exact, done };
  // Blocks until there is work for this worker: a batch (in `batch`; team_lead and
  // team_join carry team_batch()) or a column (in j).
  Task next(std::vector<int>& batch, int& j) {
    std::unique_lock<std::mutex> lock(m_);
    for (;;) {
      if (failed_) return Task::done;
      if (join_pending_) {
        join_pending_ = false;
        return Task::team_join;
      }
      // One batch while the live columns fit one solve's width, else one a worker not
      // busy with an exact phase (columns waiting for a busy worker would stall).
      const int want =
          one_batch_ || live_ <= detail::kSolveStep ? 1 : std::max(1, threads_ - exact_running_);
      if (team_ && want == 2 && batches_ == 0 && static_cast<int>(waiting_.size()) == live_ &&
          live_ <= detail::kMaxSolveWidth) {
        team_batch_.swap(waiting_);
        waiting_.clear();
        ++batches_;
        team_out_ = join_pending_ = true;
        cv_.notify_all();
        return Task::team_lead;
      }
      if (!team_out_ && !waiting_.empty() && batches_ < want) {
        int size = static_cast<int>(waiting_.size());
        if (!one_batch_) size = std::min({size, (live_ + want - 1) / want, detail::kMaxSolveWidth});
        batch.assign(waiting_.begin(), waiting_.begin() + size);
        waiting_.erase(waiting_.begin(), waiting_.begin() + size);
        ++batches_;
        return Task::admm;
      }
      // While a team is out its columns come back soon: wait for them rather than start
      // an exact phase that would keep the next team from forming.
      if (!team_out_ && !exact_.empty()) {
        j = exact_.front();
        exact_.erase(exact_.begin());
        ++exact_running_;
        return Task::exact;
      }
      if (live_ == 0) return Task::done;
      cv_.wait(lock);
    }
  }
  // The columns of the team's batch (member 0 alone changes them while it runs). Read
  // without the lock: next() fills it under the lock before either member gets its task,
  // member 1 reads it only within steps member 0 decided to take (between barriers), and
  // next() fills it again only after member 0 has returned it, past the last barrier.
  std::vector<int>& team_batch() { return team_batch_; }
  // A batch back: the columns still live, and those done with ADMM.
  void returned(const std::vector<int>& live, const std::vector<int>& done) {
    const std::lock_guard<std::mutex> lock(m_);
    waiting_.insert(waiting_.end(), live.begin(), live.end());
    exact_.insert(exact_.end(), done.begin(), done.end());
    live_ -= static_cast<int>(done.size());
    --batches_;
    team_out_ = false;
    if (live_ == 0) admm_end_ = Clock::now();
    cv_.notify_all();
  }
  void exact_done() {
    const std::lock_guard<std::mutex> lock(m_);
    --exact_running_;
    cv_.notify_all();
  }
  void fail() {
    const std::lock_guard<std::mutex> lock(m_);
    failed_ = true;
    cv_.notify_all();
  }
  Clock::time_point admm_end() const { return admm_end_; }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<int> waiting_, exact_, team_batch_;
  int live_ = 0, batches_ = 0, exact_running_ = 0;
  const int threads_;
  const bool one_batch_, team_;
  bool team_out_ = false, join_pending_ = false;
  bool failed_ = false;
  Clock::time_point admm_end_ = Clock::now();
};

}  // namespace

double projected_gradient_norm(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                               const Eigen::VectorXd& r) {
  Eigen::VectorXd g, e;
  gradient_and_rounding(A, x, r, g, e);
  return projected_norm(x, g, e);
}

Eigen::VectorXd gradient_rounding(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& r) {
  Eigen::VectorXd g, e;
  gradient_and_rounding(A, x, r, g, e);
  return e;
}

Eigen::MatrixXd solve_unconstrained(const Eigen::SparseMatrix<double>& A,
                                    const Eigen::MatrixXd& R) {
  const std::vector<int> perm = detail::fill_reducing_ordering(A);
  std::vector<int> scratch(A.rows(), -1);
  detail::CholmodFactor f;
  if (!f.factorize(detail::principal_submatrix(A, perm, scratch)))
    throw Error("solve_unconstrained: the matrix is not positive definite");
  Eigen::MatrixXd B(R.rows(), R.cols());
  for (size_t k = 0; k < perm.size(); ++k) B.row(k) = R.row(perm[k]);
  f.solve(B);
  Eigen::MatrixXd X(R.rows(), R.cols());
  for (size_t k = 0; k < perm.size(); ++k) X.row(perm[k]) = B.row(k);
  return X;
}

void check_memory(double need, double limit, const std::string& what) {
  if (limit > 0.0 && need > limit)
    throw ResourceLimit(what + " needs about " + format_bytes(need) + " of memory, more than the " +
                        format_bytes(limit) + " allowed (--max-memory)");
}

std::string format_bytes(double bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 4) {
    bytes /= 1024.0;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", bytes, units[u]);
  return buf;
}

bool BoxQpOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* w) {
    if (why) *why = w;
    return false;
  };
  auto finite_at_least = [](double v, double lo) { return std::isfinite(v) && v >= lo; };
  if (!(std::isfinite(tol) && tol >= 0.0))
    return fail("tol must be a non-negative number (0: no KKT criterion)");
  if (!(std::isfinite(accuracy) && accuracy >= 0.0))
    return fail("accuracy must be a non-negative number (0: no error-bound criterion)");
  if (tol == 0.0 && accuracy == 0.0)
    return fail("tol and accuracy cannot both be 0 (no criterion)");
  if (max_iter < 1) return fail("max_iter must be at least 1");
  if (tighten_steps < 0) return fail("tighten_steps must be >= 0 (0: no certificate steps)");
  if (!finite_at_least(tighten_above, 0.0))
    return fail("tighten_above must be a non-negative number");
  if (threads < 0) return fail("threads must be >= 0 (0: all hardware threads)");
  if (admm_iterations < 0) return fail("admm_iterations must be >= 0 (0: no ADMM)");
  if (!finite_at_least(admm_tol, 0.0)) return fail("admm_tol must be a non-negative number");
  if (!finite_at_least(admm_rho, 0.0))
    return fail("admm_rho must be a non-negative number (0: admm_rho_scale * mean(diag A))");
  if (admm_iterations > 0 && admm_rho == 0.0 &&
      !(std::isfinite(admm_rho_scale) && admm_rho_scale > 0.0))
    return fail("admm_rho_scale must be a positive number when admm_rho is 0");
  if (local_rings < 0) return fail("local_rings must be >= 0 (0: no local steps)");
  if (!(std::isfinite(local_fraction) && local_fraction > 0.0 && local_fraction <= 1.0))
    return fail("local_fraction must be in (0, 1]");
  if (!(team_solve_min_entries >= 0.0))
    return fail("team_solve_min_entries must be >= 0 (a number of factor entries)");
  if (!finite_at_least(small_change, 0.0))
    return fail("small_change must be a non-negative number");
  if (!finite_at_least(max_memory, 0.0)) return fail("max_memory must be >= 0 bytes (0: no limit)");
  return true;
}

double BoxQpOptions::admm_penalty(const Eigen::SparseMatrix<double>& A) const {
  return admm_rho > 0.0 ? admm_rho : admm_rho_scale * A.diagonal().mean();
}

namespace {

void check_sizes(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& R,
                 const KktScale& kkt_scale) {
  const Eigen::Index n = A.rows(), k = R.cols();
  if (A.cols() != n || R.rows() != n ||
      (kkt_scale.S.rows() > 0 &&
       (kkt_scale.S.cols() != n || kkt_scale.s0.rows() != kkt_scale.S.rows() ||
        kkt_scale.s0.cols() != k)) ||
      (kkt_scale.c.size() > 0 &&
       (kkt_scale.c.rows() != kkt_scale.S.rows() || kkt_scale.c.cols() != k)))
    throw Error("solve_box_qp: inconsistent sizes");
}

// Both entry points: from `start` when given (labels read from it), else from ADMM's
// prediction or the unconstrained solution.
BoxQpResult solve(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& R,
                  const KktScale& kkt_scale, const BoxQpOptions& opt,
                  const Eigen::MatrixXd* start) {
  const int n = static_cast<int>(A.rows());
  const int k = static_cast<int>(R.cols());
  BoxQpResult res;
  res.X.resize(n, k);
  res.columns.resize(k);
  res.threads = std::max(1, std::min(detail::resolve_threads(opt.threads), k));
  if (n == 0) {  // nothing free: every answer is exact
    for (HandleReport& c : res.columns) c.error_bound = c.output_error_bound = 0.0;
    return res;
  }

  auto t0 = Clock::now();
  double lnz = 0.0;
  const std::vector<int> perm = detail::fill_reducing_ordering(A, &lnz);
  res.seconds_analyse = seconds_since(t0);

  // Peak memory, before anything large is allocated: the warm start holds the shared
  // factor, the permuted matrix and its n x k work arrays (ADMM: nine of them plus the
  // Anderson history); the exact phase holds, per thread, one reduced factor, its block of
  // the permuted matrix three times (ours and CHOLMOD's two transposes) and the column's
  // work arrays (8 of doubles, 6 of ints, 3 of labels), and once the permuted matrix its
  // blocks come from. Both hold X, X0 and the active-set labels.
  {
    const double nk = double(n) * k, F = detail::factor_bytes_for(lnz);
    // The certificate's factor of A is held throughout (and one of A - sigma I briefly).
    const double both = 2.0 * nk * sizeof(double) + nk + F;
    const double admm_mem =
        std::clamp(std::floor(double(1 << 30) / (2.0 * nk * sizeof(double))), 0.0, 5.0);
    const double warm =
        F + 1.5 * A.nonZeros() * (sizeof(double) + sizeof(int)) +
        (opt.admm_iterations > 0 ? (9.0 + 2.0 * admm_mem) * nk : 1.0 * nk) * sizeof(double);
    const double lower = 0.6 * A.nonZeros() * (sizeof(double) + sizeof(int));  // A(perm, perm)
    const double exact =
        res.threads * (F + 3.0 * lower + n * (6.0 * sizeof(int) + 3.0 + 8.0 * sizeof(double))) +
        lower;
    res.memory_estimate = both + std::max(warm, exact);
    res.factor_nnz = lnz;
    check_memory(res.memory_estimate, opt.max_memory,
                 "the solve (" + std::to_string(n) + " free vertices, " + std::to_string(k) +
                     " handles, factor with " + std::to_string(static_cast<long long>(lnz)) +
                     " non-zeros, " + std::to_string(res.threads) + " threads)");
  }

  // Warm start on all columns at once with one factorisation (BLAS threads for it).
  t0 = Clock::now();
  std::vector<int> scratch(n, -1);
  Eigen::MatrixXd X0;  // the unconstrained start (without ADMM)
  std::vector<std::vector<char>> state0(k, std::vector<char>(n, kFree));
  // Kept for the exact phase, which takes its free blocks from it.
  const detail::LowerCsc Aperm = detail::principal_submatrix(A, perm, scratch);
  // The exact phase's factor and scratch for each worker.
  std::vector<std::unique_ptr<detail::CholmodFactor>> factors(res.threads);
  std::vector<std::vector<int>> scratches(res.threads, std::vector<int>(n, -1));
  for (auto& f : factors) f = std::make_unique<detail::CholmodFactor>();
  const Eigen::VectorXd diag = A.diagonal();
  // The certificate's lambda_min bound and factor of A, shared by every column.
  const detail::Certifier cert(A, perm, Aperm);
  res.lambda_min_bound = cert.lambda_lb();
  res.seconds_certify = cert.seconds();
  std::vector<std::unique_ptr<detail::SolveContext>> cert_contexts(res.threads);
  for (auto& c : cert_contexts) c = std::make_unique<detail::SolveContext>();
  const Problem P{A, diag, perm, Aperm, kkt_scale, cert};
  // Weights below a hundredth of the asked accuracy start at 0: they move the bound about
  // as much, and leaving them out keeps each factorisation to the function's support (the
  // certificate releases any that matter).
  const double tail = 0.01 * (opt.accuracy > 0.0 ? opt.accuracy : opt.tol);
  if (start) {
    X0 = *start;
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < n; ++i) {
        if (X0(i, j) <= tail) state0[j][i] = kLower;
        if (X0(i, j) >= 1.0) state0[j][i] = kUpper;
      }
  } else {
    detail::CholmodFactor f;
    auto to_perm = [&](const Eigen::MatrixXd& M) {
      Eigen::MatrixXd B(n, M.cols());
      for (int q = 0; q < n; ++q) B.row(q) = M.row(perm[q]);
      return B;
    };
    auto from_perm = [&](const Eigen::MatrixXd& B, Eigen::MatrixXd& M) {
      for (int q = 0; q < n; ++q) M.row(perm[q]) = B.row(q);
    };
    if (opt.admm_iterations > 0) {
      const double rho = opt.admm_penalty(A);
      if (!f.factorize(Aperm, rho)) throw Error("solve_box_qp: A + rho I is not positive definite");
      res.factor_nnz = f.factor_nnz();
      res.seconds_warm = seconds_since(t0);
      // Memory 5, less when the history (2 mem n k doubles) would pass 1 GiB (thousands of
      // handles): mem 0 is plain ADMM, slower to predict but as exact in the end.
      const double per_slot = 2.0 * n * k * sizeof(double);
      const AdmmSetup setup{
          f,
          to_perm(R),
          rho,
          opt.admm_tol,
          opt.admm_iterations,
          static_cast<int>(std::clamp(std::floor(double(1 << 30) / per_slot), 0.0, 5.0)),
          opt.cancel,
          f.factor_nnz() >= opt.team_solve_min_entries && f.plan_team_solve()};
      std::vector<AdmmColumn> columns(k);
      std::vector<int> admm_its(k, 0);
      for (auto& c : columns) {
        c.dF.resize(n, setup.mem);
        c.dG.resize(n, setup.mem);
        c.H = Eigen::MatrixXd::Zero(setup.mem, setup.mem);
        c.prevF.resize(n);
        c.prevG.resize(n);
      }
      Eigen::MatrixXd v = Eigen::MatrixXd::Zero(n, k);
      res.X.setZero();
      // Labels from the prediction: at a bound where the dual says so, and lower where the
      // predicted weight is below 1% of the tolerance: so small a weight moves the relative
      // KKT residual by about as much, so the exact phase leaves the far tail (a third of
      // the free vertices on the hand, 1e-30..1e-10) out of its factorisations; the
      // certificate still decides, and releases any that matter (`tail`).
      auto label = [&](int j) {
        for (int q = 0; q < n; ++q) {
          const int i = perm[q];
          const double z = std::clamp(v(q, j), 0.0, 1.0), u = v(q, j) - z;
          res.X(i, j) = z;
          if (z <= tail || (z <= 0.0 && u < 0.0)) state0[j][i] = kLower;
          if (z >= 1.0 && u > 0.0) state0[j][i] = kUpper;
        }
      };
      // ADMM and the exact phase on the same workers: columns leave ADMM at different
      // iterations (101-218 on the hand), and a solve costs about the same for 1 column as
      // for 8, so the late ones share one solve while the other workers certify the rest.
      AdmmSchedule schedule(k, res.threads, !opt.admm_parallel_columns, setup.planned);
      AdmmTeam team;
      std::vector<std::unique_ptr<detail::SolveContext>> contexts(res.threads);
      for (auto& c : contexts) c = std::make_unique<detail::SolveContext>();
      std::vector<AdmmWork> work(res.threads);
      const int old_blas = res.threads > 1 ? detail::set_blas_threads(1) : 0;
      const auto t_phases = Clock::now();
      std::exception_ptr error;
      std::mutex error_mutex;
      auto worker = [&](int w) {
        std::vector<int> batch, done;
        for (;;) {
          int j = -1;
          const auto task = schedule.next(batch, j);
          if (task == AdmmSchedule::Task::done) return;
          try {
            if (task == AdmmSchedule::Task::team_join) {
              std::vector<int> none;
              admm_steps(setup, schedule.team_batch(), none, v, columns, work[w], *contexts[w],
                         kAdmmSteps, &team, 1);
            } else if (task == AdmmSchedule::Task::admm || task == AdmmSchedule::Task::team_lead) {
              const bool lead = task == AdmmSchedule::Task::team_lead;
              std::vector<int>& cols = lead ? schedule.team_batch() : batch;
              done.clear();
              admm_steps(setup, cols, done, v, columns, work[w], *contexts[w], kAdmmSteps,
                         lead ? &team : nullptr, 0);
              for (int d : done) {
                label(d);
                admm_its[d] = columns[d].its;
                columns[d] = AdmmColumn();  // its history is no longer needed
              }
              schedule.returned(cols, done);
            } else {
              res.columns[j] = solve_column(P, j, R.col(j), state0[j], res.X.col(j), opt,
                                            *factors[w], scratches[w], *cert_contexts[w]);
              if (opt.columns_done) ++*opt.columns_done;
              schedule.exact_done();
            }
          } catch (...) {
            {
              const std::lock_guard<std::mutex> lock(error_mutex);
              if (!error) error = std::current_exception();
            }
            schedule.fail();
            return;
          }
        }
      };
      {
        std::vector<std::thread> pool;
        for (int t = 1; t < res.threads; ++t) pool.emplace_back(worker, t);
        worker(0);
        for (auto& t : pool) t.join();
      }
      if (old_blas > 0) detail::set_blas_threads(old_blas);
      if (error) std::rethrow_exception(error);
      for (int j = 0; j < k; ++j) res.admm_iterations = std::max(res.admm_iterations, admm_its[j]);
      res.seconds_warm += std::chrono::duration<double>(schedule.admm_end() - t_phases).count();
      res.seconds_active_set = seconds_since(schedule.admm_end());
      return res;
    }
    if (!f.factorize(Aperm)) throw Error("solve_box_qp: the matrix is not positive definite");
    res.factor_nnz = f.factor_nnz();
    Eigen::MatrixXd B = to_perm(R);
    f.solve(B);
    X0.resize(n, k);
    from_perm(B, X0);
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < n; ++i) {
        if (X0(i, j) < 0.0) state0[j][i] = kLower;
        if (X0(i, j) > 1.0) state0[j][i] = kUpper;
      }
  }
  res.seconds_warm = seconds_since(t0);

  // Exact phase from the unconstrained start, columns in parallel, one BLAS thread each
  // when there are several.
  t0 = Clock::now();
  const int old_blas = res.threads > 1 ? detail::set_blas_threads(1) : 0;
  res.X = X0.cwiseMax(0.0).cwiseMin(1.0);
  detail::parallel_for(k, res.threads, [&](int j, int w) {
    res.columns[j] = solve_column(P, j, R.col(j), state0[j], res.X.col(j), opt, *factors[w],
                                  scratches[w], *cert_contexts[w]);
    if (opt.columns_done) ++*opt.columns_done;
  });
  if (old_blas > 0) detail::set_blas_threads(old_blas);
  res.seconds_active_set = seconds_since(t0);
  return res;
}

}  // namespace

BoxQpResult solve_box_qp(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& R,
                         const KktScale& kkt_scale, const BoxQpOptions& opt) {
  if (std::string why; !opt.is_valid(&why)) throw InvalidInput("solve_box_qp: " + why);
  check_sizes(A, R, kkt_scale);
  return solve(A, R, kkt_scale, opt, nullptr);
}

BoxQpResult solve_box_qp(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& R,
                         const KktScale& kkt_scale, const BoxQpOptions& opt,
                         const Eigen::MatrixXd& start) {
  if (std::string why; !opt.is_valid(&why)) throw InvalidInput("solve_box_qp: " + why);
  check_sizes(A, R, kkt_scale);
  if (start.rows() != A.rows() || start.cols() != R.cols())
    throw Error("solve_box_qp: the start is not #n by #k");
  return solve(A, R, kkt_scale, opt, &start);
}

}  // namespace bbw
