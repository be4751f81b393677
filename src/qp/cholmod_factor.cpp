#include "qp/cholmod_factor.hpp"

#include <cstdint>

#include <Eigen/Dense>

#include "qp/supernodal_solve.hpp"

#include <cholmod.h>
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace bbw::detail {

LowerCsc lower_of(const Eigen::SparseMatrix<double>& A) {
  std::vector<int> S(A.rows());
  for (int k = 0; k < A.rows(); ++k) S[k] = k;
  std::vector<int> scratch(A.rows(), -1);
  return principal_submatrix(A, S, scratch);
}

LowerCsc principal_submatrix(const Eigen::SparseMatrix<double>& A, const std::vector<int>& S,
                             std::vector<int>& scratch) {
  const int n = static_cast<int>(S.size());
  for (int k = 0; k < n; ++k) scratch[S[k]] = k;
  LowerCsc out;
  out.n = n;
  out.p.assign(n + 1, 0);
  // Count, then fill: column k of the submatrix is column S[k] of A (A is symmetric,
  // so its column holds the row of the entries we keep).
  for (int k = 0; k < n; ++k) {
    int cnt = 0;
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, S[k]); it; ++it) {
      const int r = scratch[it.row()];
      cnt += (r >= k);
    }
    out.p[k + 1] = out.p[k] + cnt;
  }
  out.i.resize(out.p[n]);
  out.x.resize(out.p[n]);
  for (int k = 0; k < n; ++k) {
    int q = out.p[k];
    const int begin = q;
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, S[k]); it; ++it) {
      const int r = scratch[it.row()];
      if (r >= k) {
        out.i[q] = r;
        out.x[q] = it.value();
        ++q;
      }
    }
    // CHOLMOD wants sorted row indices within a column for a packed matrix.
    std::vector<std::pair<int, double>> tmp;
    tmp.reserve(q - begin);
    for (int t = begin; t < q; ++t) tmp.emplace_back(out.i[t], out.x[t]);
    std::sort(tmp.begin(), tmp.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (int t = begin; t < q; ++t) {
      out.i[t] = tmp[t - begin].first;
      out.x[t] = tmp[t - begin].second;
    }
  }
  for (int k = 0; k < n; ++k) scratch[S[k]] = -1;
  return out;
}

LowerCsc ordered_principal_submatrix(const LowerCsc& P, const std::vector<int>& F,
                                     std::vector<int>& scratch) {
  const int m = static_cast<int>(F.size());
  for (int k = 0; k < m; ++k) scratch[F[k]] = k;
  LowerCsc out;
  out.n = m;
  out.p.assign(m + 1, 0);
  for (int k = 0; k < m; ++k) {
    int cnt = 0;
    for (int t = P.p[F[k]]; t < P.p[F[k] + 1]; ++t) cnt += scratch[P.i[t]] >= 0;
    out.p[k + 1] = out.p[k] + cnt;
  }
  out.i.resize(out.p[m]);
  out.x.resize(out.p[m]);
  for (int k = 0, q = 0; k < m; ++k)
    for (int t = P.p[F[k]]; t < P.p[F[k] + 1]; ++t)
      if (const int r = scratch[P.i[t]]; r >= 0) {
        out.i[q] = r;  // increasing with P.i[t], since F is
        out.x[q++] = P.x[t];
      }
  for (int k = 0; k < m; ++k) scratch[F[k]] = -1;
  return out;
}

namespace {

cholmod_sparse view(const LowerCsc& A) {
  cholmod_sparse s;
  std::memset(&s, 0, sizeof(s));
  s.nrow = s.ncol = A.n;
  s.nzmax = A.i.size();
  s.p = const_cast<int*>(A.p.data());
  s.i = const_cast<int*>(A.i.data());
  s.x = const_cast<double*>(A.x.data());
  s.stype = -1;  // lower triangle of a symmetric matrix
  s.itype = CHOLMOD_INT;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

}  // namespace

std::vector<int> fill_reducing_ordering(const Eigen::SparseMatrix<double>& A, double* factor_nnz) {
  LowerCsc low = lower_of(A);
  cholmod_common c;
  cholmod_start(&c);
  c.print = 0;
  c.error_handler = nullptr;
  cholmod_sparse s = view(low);
  std::vector<int> perm(low.n);
  // Pattern-only analysis: the default strategy tries AMD, then METIS / nested
  // dissection when AMD's fill is high, and keeps the best.
  cholmod_factor* L = cholmod_analyze(&s, &c);
  if (!L) {
    cholmod_finish(&c);
    throw std::runtime_error("CHOLMOD analysis failed");
  }
  const int* P = static_cast<const int*>(L->Perm);
  std::copy(P, P + low.n, perm.begin());
  if (factor_nnz) *factor_nnz = c.lnz;
  cholmod_free_factor(&L, &c);
  cholmod_finish(&c);
  return perm;
}

struct CholmodFactor::Impl {
  cholmod_common c;
  cholmod_factor* L = nullptr;
  SolveContext own;  // for solve(B)
  SolvePlan plan;    // for team_solve, when planned
  bool planned = false;
  Impl() {
    cholmod_start(&c);
    c.print = 0;
    c.error_handler = nullptr;
    c.nmethods = 1;
    c.method[0].ordering = CHOLMOD_NATURAL;
    c.postorder = 1;
    c.supernodal = CHOLMOD_SUPERNODAL;
  }
  ~Impl() {
    if (L) cholmod_free_factor(&L, &c);
    cholmod_finish(&c);
  }
};

CholmodFactor::CholmodFactor() : impl_(std::make_unique<Impl>()) {}
CholmodFactor::~CholmodFactor() = default;

namespace {

thread_local int serial_openmp_depth = 0;

using OmpGetFn = int (*)();
using OmpSetFn = void (*)(int);
const OmpGetFn omp_get_levels =
    reinterpret_cast<OmpGetFn>(dlsym(RTLD_DEFAULT, "omp_get_max_active_levels"));
const OmpSetFn omp_set_levels =
    reinterpret_cast<OmpSetFn>(dlsym(RTLD_DEFAULT, "omp_set_max_active_levels"));

}  // namespace

SerialOpenMpScope::SerialOpenMpScope() {
  ++serial_openmp_depth;
  if (omp_get_levels && omp_set_levels) {
    old_levels_ = omp_get_levels();
    if (old_levels_ != 0) omp_set_levels(0);
  }
}

SerialOpenMpScope::~SerialOpenMpScope() {
  if (omp_get_levels && omp_set_levels && old_levels_ != 0) omp_set_levels(old_levels_);
  --serial_openmp_depth;
}

bool CholmodFactor::factorize(const LowerCsc& A, double shift) {
  const SerialOpenMpScope serial;
  impl_->planned = false;
  if (impl_->L) cholmod_free_factor(&impl_->L, &impl_->c);
  cholmod_sparse s = view(A);
  impl_->L = cholmod_analyze(&s, &impl_->c);
  if (!impl_->L) return false;
  double beta[2] = {shift, 0.0};
  const int ok = cholmod_factorize_p(&s, beta, nullptr, 0, impl_->L, &impl_->c);
  return ok && impl_->c.status == CHOLMOD_OK && impl_->L->minor == impl_->L->n;
}

namespace {

SupernodalFactor supernodal_view(const cholmod_factor* L) {
  SupernodalFactor F;
  F.n = static_cast<int>(L->n);
  F.nsuper = static_cast<int>(L->nsuper);
  F.super = static_cast<const int*>(L->super);
  F.pi = static_cast<const int*>(L->pi);
  F.px = static_cast<const int*>(L->px);
  F.rows = static_cast<const int*>(L->s);
  F.x = static_cast<const double*>(L->x);
  return F;
}

// Rows r0..r1-1 of the factor's order: B's rows permuted into rows of `w` values of Y (the
// padding zero), and back.
void rows_in(const cholmod_factor* L, const Eigen::Ref<Eigen::MatrixXd>& B, double* Y, int w,
             int r0, int r1) {
  const int* perm = static_cast<const int*>(L->Perm);
  const int k = static_cast<int>(B.cols());
  for (int i = r0; i < r1; ++i) {
    double* y = Y + static_cast<size_t>(i) * w;
    const int src = perm ? perm[i] : i;
    for (int c = 0; c < k; ++c) y[c] = B(src, c);
    for (int c = k; c < w; ++c) y[c] = 0.0;
  }
}
void rows_out(const cholmod_factor* L, const double* Y, int w, int r0, int r1,
              Eigen::Ref<Eigen::MatrixXd> B) {
  const int* perm = static_cast<const int*>(L->Perm);
  const int k = static_cast<int>(B.cols());
  for (int i = r0; i < r1; ++i) {
    const double* y = Y + static_cast<size_t>(i) * w;
    const int dst = perm ? perm[i] : i;
    for (int c = 0; c < k; ++c) B(dst, c) = y[c];
  }
}

// The first 64-byte aligned element of v, which holds `need` doubles past it.
double* aligned_rows(std::vector<double>& v, size_t need) {
  if (v.size() < need + 8) v.resize(need + 8);
  double* Y = v.data();
  while (reinterpret_cast<std::uintptr_t>(Y) % 64 != 0) ++Y;
  return Y;
}

}  // namespace

// The solution and workspace arrays stay allocated between solves (cholmod_solve2
// reuses them while the sizes match): no allocation, and no page faults, per solve.
struct SolveContext::Impl {
  cholmod_common common;
  cholmod_dense *X_work = nullptr, *Y_work = nullptr, *E_work = nullptr;
  const SolveContext::Kernel kernel;
  explicit Impl(SolveContext::Kernel kernel_) : kernel(kernel_) {
    cholmod_start(&common);
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Impl() {
    cholmod_free_dense(&X_work, &common);
    cholmod_free_dense(&Y_work, &common);
    cholmod_free_dense(&E_work, &common);
    cholmod_finish(&common);
  }
  void solve(cholmod_factor* L, Eigen::Ref<Eigen::MatrixXd> B) {
    if (!L) throw std::logic_error("CholmodFactor::solve before factorize");
    if (B.size() == 0) return;
    const int width = solve_width(static_cast<int>(B.cols()));
    // One right-hand side too: CHOLMOD's single-column solve calls BLAS per supernode, and
    // OpenBLAS serialises concurrent calls on a lock (the coupled solve of the hand spent
    // 43 s of 115 s in the kernel on it; 6 s of 78 s with ours).
    using Kernel = SolveContext::Kernel;
    const bool ours_fit =
        L->is_super && L->is_ll && L->xtype == CHOLMOD_REAL && width <= kMaxSolveWidth;
    if (kernel == Kernel::avx2 || kernel == Kernel::avx512) {
      if (!ours_fit)
        throw std::invalid_argument("CholmodFactor::solve: our kernel takes a supernodal LL' " +
                                    std::string("factor and at most ") +
                                    std::to_string(kMaxSolveWidth) + " right-hand sides");
      solve_rows(L, B, width, kernel == Kernel::avx2 ? SolveIsa::avx2 : SolveIsa::avx512);
      return;
    }
    if (kernel == Kernel::automatic && ours_fit && supernodal_solve_available()) {
      solve_rows(L, B, width, SolveIsa::best);
      return;
    }
    cholmod_dense b;
    std::memset(&b, 0, sizeof(b));
    b.nrow = B.rows();
    b.ncol = B.cols();
    b.nzmax = B.size();
    b.d = B.outerStride();
    b.x = B.data();
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, L, &b, nullptr, &X_work, nullptr, &Y_work, &E_work, &common))
      throw std::runtime_error("CHOLMOD solve failed");
    for (Eigen::Index c = 0; c < B.cols(); ++c)
      std::memcpy(B.col(c).data(), static_cast<const double*>(X_work->x) + c * B.rows(),
                  sizeof(double) * B.rows());
  }

  // Right-hand sides permuted into rows of `w` values (the array 64-byte aligned, zero
  // padding), solved by our supernodal kernel, permuted back.
  std::vector<double> rows_work;
  void solve_rows(const cholmod_factor* L, Eigen::Ref<Eigen::MatrixXd> B, int w, SolveIsa isa) {
    const int n = static_cast<int>(L->n);
    double* Y = aligned_rows(rows_work, static_cast<size_t>(n) * w);
    rows_in(L, B, Y, w, 0, n);
    supernodal_solve(supernodal_view(L), Y, w, isa);
    rows_out(L, Y, w, 0, n, B);
  }
};

SolveContext::SolveContext(Kernel kernel) : impl_(std::make_unique<Impl>(kernel)) {}
SolveContext::~SolveContext() = default;

void CholmodFactor::solve(Eigen::Ref<Eigen::MatrixXd> B, SolveContext& context) const {
  context.impl_->solve(impl_->L, B);
}

void CholmodFactor::solve(Eigen::Ref<Eigen::MatrixXd> B) {
  solve(B, impl_->own);
}

bool CholmodFactor::plan_team_solve() {
  const cholmod_factor* L = impl_->L;
  if (!L || !L->is_super || !L->is_ll || L->xtype != CHOLMOD_REAL || !supernodal_solve_available())
    return false;
  impl_->plan = make_solve_plan(supernodal_view(L));
  impl_->planned = true;
  return true;
}

void CholmodFactor::reserve_team_solve(TeamSolveState& state) const {
  if (!impl_->planned)
    throw std::logic_error("CholmodFactor::reserve_team_solve before plan_team_solve");
  state.Y = aligned_rows(
      state.rows,
      static_cast<size_t>(impl_->plan.rows(static_cast<int>(impl_->L->n))) * kMaxSolveWidth);
}

void CholmodFactor::team_plan_work(double work[3]) const {
  work[0] = impl_->plan.work[0];
  work[1] = impl_->plan.work[1];
  work[2] = impl_->plan.top_work;
}

void CholmodFactor::team_solve(Eigen::Ref<Eigen::MatrixXd> B, TeamSolveState& state, int member,
                               int members, std::barrier<>* barrier) const {
  const cholmod_factor* L = impl_->L;
  if (!impl_->planned) throw std::logic_error("CholmodFactor::team_solve before plan_team_solve");
  const int n = static_cast<int>(L->n), k = static_cast<int>(B.cols());
  if (B.rows() != n || k > kMaxSolveWidth || !state.Y)
    throw std::invalid_argument("CholmodFactor::team_solve: wrong sizes");
  if (k == 0) return;
  const int w = solve_width(k);
  const SupernodalFactor F = supernodal_view(L);
  const SolvePlan& plan = impl_->plan;
  double* Y = state.Y;
  auto sync = [&] {
    if (members > 1) barrier->arrive_and_wait();
  };
  // Each member permutes its share of the rows in and, at the end, out.
  const int r0 = static_cast<int>(static_cast<long>(n) * member / members);
  const int r1 = static_cast<int>(static_cast<long>(n) * (member + 1) / members);
  rows_in(L, B, Y, w, r0, r1);
  sync();
  for (int b = member; b < 2; b += members) planned_forward(F, plan, b, Y, w);
  sync();
  planned_top(F, plan, Y, w, member, members);
  sync();
  for (int b = member; b < 2; b += members) planned_backward(F, plan, b, Y, w);
  sync();
  rows_out(L, Y, w, r0, r1, B);
  sync();
}

double CholmodFactor::backward_error_bound() const {
  const cholmod_factor* L = impl_->L;
  if (!L || !L->is_super || !L->is_ll || L->xtype != CHOLMOD_REAL)
    throw std::logic_error("CholmodFactor::backward_error_bound: no supernodal LL' factor");
  const SupernodalFactor F = supernodal_view(L);
  // u = |L|^T 1 (column sums), v = |L| u; c = most stored entries in a row.
  std::vector<double> u(F.n, 0.0), v(F.n, 0.0);
  std::vector<int> count(F.n, 0);
  for (int s = 0; s < F.nsuper; ++s) {
    const int k1 = F.super[s], ncols = F.super[s + 1] - k1;
    const int nsrow = F.pi[s + 1] - F.pi[s];
    const int* rows = F.rows + F.pi[s];
    const double* x = F.x + F.px[s];
    for (int c = 0; c < ncols; ++c) {
      double sum = 0.0;
      for (int r = c; r < nsrow; ++r) {
        sum += std::abs(x[r + static_cast<size_t>(c) * nsrow]);
        ++count[rows[r]];
      }
      u[k1 + c] = sum;
    }
  }
  for (int s = 0; s < F.nsuper; ++s) {
    const int k1 = F.super[s], ncols = F.super[s + 1] - k1;
    const int nsrow = F.pi[s + 1] - F.pi[s];
    const int* rows = F.rows + F.pi[s];
    const double* x = F.x + F.px[s];
    for (int c = 0; c < ncols; ++c)
      for (int r = c; r < nsrow; ++r)
        v[rows[r]] += std::abs(x[r + static_cast<size_t>(c) * nsrow]) * u[k1 + c];
  }
  double vmax = 0.0;
  int cmax = 0;
  for (int i = 0; i < F.n; ++i) {
    vmax = std::max(vmax, v[i]);
    cmax = std::max(cmax, count[i]);
  }
  const double unit = std::numeric_limits<double>::epsilon() / 2.0;
  auto gamma = [&](double m) { return m * unit / (1.0 - m * unit); };
  // The sums of non-negative terms above are themselves rounded: at most gamma_{n + c}.
  return gamma(cmax + 1.0) * vmax * (1.0 + gamma(2.0 * F.n + 2.0 * cmax + 2.0));
}

double CholmodFactor::max_inverse_diagonal(int* argmax) const {
  const cholmod_factor* L = impl_->L;
  if (!L || !L->is_super || !L->is_ll || L->xtype != CHOLMOD_REAL)
    throw std::logic_error("CholmodFactor::max_inverse_diagonal: no supernodal LL' factor");
  const SupernodalFactor F = supernodal_view(L);
  using Mat = Eigen::MatrixXd;
  using Map = Eigen::Map<const Mat, 0, Eigen::OuterStride<>>;
  std::vector<double> Z(static_cast<size_t>(L->xsize), 0.0);
  std::vector<int> super_of(F.n), pos(F.n, -1);
  for (int s = 0; s < F.nsuper; ++s)
    for (int c = F.super[s]; c < F.super[s + 1]; ++c) super_of[c] = s;
  double zmax = 0.0;
  int best = 0;
  Mat U, ZRR, ZRJ, Linv, ZJJ;
  // Takahashi's recurrences by supernodes, from the root: with J a supernode's columns and
  // R the rows below them, Z_RJ = -Z_RR L_RJ L_JJ^-1 and
  // Z_JJ = (L_JJ L_JJ^T)^-1 - (L_RJ L_JJ^-1)^T Z_RJ; Z_RR lies in the ancestors' blocks.
  for (int s = F.nsuper - 1; s >= 0; --s) {
    const int k1 = F.super[s], nc = F.super[s + 1] - k1;
    const int nsrow = F.pi[s + 1] - F.pi[s], nr = nsrow - nc;
    const int* R = F.rows + F.pi[s] + nc;
    const Map Ls(F.x + F.px[s], nsrow, nc, Eigen::OuterStride<>(nsrow));
    const Mat LJJ = Ls.topRows(nc).triangularView<Eigen::Lower>();
    Linv = LJJ.triangularView<Eigen::Lower>().solve(Mat::Identity(nc, nc));
    ZJJ.noalias() = Linv.transpose() * Linv;
    if (nr > 0) {
      U = LJJ.triangularView<Eigen::Lower>().solve<Eigen::OnTheRight>(Mat(Ls.bottomRows(nr)));
      ZRR.resize(nr, nr);
      for (int c = 0; c < nr;) {
        const int t = super_of[R[c]];
        const int tn = F.pi[t + 1] - F.pi[t];
        const int* trows = F.rows + F.pi[t];
        for (int q = 0; q < tn; ++q) pos[trows[q]] = q;
        const double* Zt = Z.data() + F.px[t];
        for (; c < nr && super_of[R[c]] == t; ++c) {
          const double* col = Zt + static_cast<size_t>(R[c] - F.super[t]) * tn;
          for (int c2 = c; c2 < nr; ++c2) ZRR(c2, c) = col[pos[R[c2]]];
        }
      }
      ZRJ.noalias() = -(ZRR.selfadjointView<Eigen::Lower>() * U);
      ZJJ.noalias() -= U.transpose() * ZRJ;
    }
    double* Zs = Z.data() + F.px[s];
    for (int c = 0; c < nc; ++c) {
      for (int r = c; r < nc; ++r) Zs[r + static_cast<size_t>(c) * nsrow] = ZJJ(r, c);
      for (int r = 0; r < nr; ++r) Zs[nc + r + static_cast<size_t>(c) * nsrow] = ZRJ(r, c);
      if (ZJJ(c, c) > zmax) {
        zmax = ZJJ(c, c);
        best = k1 + c;
      }
    }
  }
  if (argmax) {
    const int* perm = static_cast<const int*>(L->Perm);
    *argmax = perm ? perm[best] : best;
  }
  return zmax;
}

double CholmodFactor::factor_nnz() const {
  if (!impl_->L) return 0.0;
  if (impl_->L->is_super) {
    // Supernodal: the stored blocks, as CHOLMOD counts them.
    return static_cast<double>(impl_->L->xsize);
  }
  return static_cast<double>(impl_->L->nzmax);
}

int set_blas_threads(int n) {
  using SetFn = void (*)(int);
  using GetFn = int (*)();
  static_assert(sizeof(SetFn) == sizeof(void*));
  auto set = reinterpret_cast<SetFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  auto get = reinterpret_cast<GetFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (!set || !get) return 0;
  const int old = get();
  set(n);
  return old;
}

}  // namespace bbw::detail

// libgomp's entry for `#pragma omp parallel` (GCC >= 4.9), the only one CHOLMOD calls. A
// program linking this file exports it, so CHOLMOD's calls come here first (symbol
// interposition). Inside a SerialOpenMpScope of this thread the body runs here, as an
// orphaned region of one thread: CHOLMOD's bodies split their loops by omp_get_num_threads()
// and omp_get_thread_num(), which are 1 and 0 outside a team. Everywhere else, the call
// goes on to libgomp as if this were not here.
extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags) {
  using ParallelFn = void (*)(void (*)(void*), void*, unsigned, unsigned);
  static const auto next = reinterpret_cast<ParallelFn>(dlsym(RTLD_NEXT, "GOMP_parallel"));
  if (bbw::detail::serial_openmp_depth > 0 || !next) {
    fn(data);
    return;
  }
  next(fn, data, num_threads, flags);
}
