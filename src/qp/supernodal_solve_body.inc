// The supernodal solve, written once in the vector operations V, kLanes, zero, set1, load,
// store, fmadd, fnmadd, mul and sub of the namespace that includes it (see
// supernodal_solve.cpp, which includes it once per instruction set).

// Right-hand sides a pass of the kernel carries (a chunk of each row of S): the widest
// multiple of kLanes dividing S whose kMaxBlock rows of accumulators, one loaded row and
// the broadcast factor value fit the vector registers. AVX-512's 32 take a whole row of up
// to 32; AVX2's 16 take 8 of 16 or 32 and 12 of 24 (whole rows of 16 spilled: 2.3x the
// AVX-512 time on the hand, bench/bench_solve.cpp). The chunks of a supernode are done
// one after another while its block of the factor is in cache.
template <int S>
constexpr int chunk_width() {
  for (int w = S; w > kLanes; w -= kLanes)
    if (S % w == 0 && (kMaxBlock + 1) * (w / kLanes) + 1 <= kRegisters) return w;
  return kLanes;
}

// In the functions below, S is the length of a row of Y (its stride) and W the values of
// it a pass carries (chunk_width), from the pointers they are given.

// Own rows i0 .. i0+B-1 of a supernode in the forward sweep: the updates from its earlier
// columns accumulated in registers (the rows are independent, so B x NV chains), then
// the B x B triangle at the diagonal.
template <int S, int W, int B>
BBW_SOLVE_INLINE void forward_own_rows(const double* Ls, int nsrow, double* Ys, int i0) {
  constexpr int NV = W / kLanes;
  V acc[B][NV];
  for (int q = 0; q < B; ++q)
    for (int v = 0; v < NV; ++v) acc[q][v] = zero();
  for (int c = 0; c < i0; ++c) {
    const double* Lc = Ls + std::size_t(c) * nsrow + i0;
    const double* yc = Ys + std::size_t(c) * S;
    V yv[NV];
    for (int v = 0; v < NV; ++v) yv[v] = load(yc + v * kLanes);
    for (int q = 0; q < B; ++q) {
      const V a = set1(Lc[q]);
      for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
    }
  }
  for (int q = 0; q < B; ++q) {
    double* yq = Ys + std::size_t(i0 + q) * S;
    V t[NV];
    for (int v = 0; v < NV; ++v) t[v] = sub(load(yq + v * kLanes), acc[q][v]);
    for (int p = 0; p < q; ++p) {
      const V a = set1(Ls[std::size_t(i0 + p) * nsrow + i0 + q]);
      const double* yp = Ys + std::size_t(i0 + p) * S;
      for (int v = 0; v < NV; ++v) t[v] = fnmadd(a, load(yp + v * kLanes), t[v]);
    }
    const V d = set1(1.0 / Ls[std::size_t(i0 + q) * nsrow + i0 + q]);
    for (int v = 0; v < NV; ++v) store(yq + v * kLanes, mul(t[v], d));
  }
}

// Rows below a supernode's columns in the forward sweep, B at a time: each row's
// update from every column of the supernode accumulated in registers.
template <int S, int W, int B>
BBW_SOLVE_INLINE void forward_rows_below(const double* Ls, int nscol, int nsrow, const int* r,
                                         double* Y, const double* Ys, int i) {
  constexpr int NV = W / kLanes;
  V acc[B][NV];
  for (int q = 0; q < B; ++q)
    for (int v = 0; v < NV; ++v) acc[q][v] = zero();
  for (int j = 0; j < nscol; ++j) {
    const double* Lij = Ls + std::size_t(j) * nsrow + nscol + i;
    const double* yj = Ys + std::size_t(j) * S;
    V yv[NV];
    for (int v = 0; v < NV; ++v) yv[v] = load(yj + v * kLanes);
    for (int q = 0; q < B; ++q) {
      const V a = set1(Lij[q]);
      for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
    }
  }
  for (int q = 0; q < B; ++q) {
    double* yr = Y + std::size_t(r[i + q]) * S;
    for (int v = 0; v < NV; ++v) store(yr + v * kLanes, sub(load(yr + v * kLanes), acc[q][v]));
  }
}

// Columns j0 .. j0+B-1 of a supernode in the backward sweep: the products with every
// later row (its own rows above the block, then the rows below the supernode), B columns
// a pass so each row is loaded once for B of them, then the B x B triangle.
template <int S, int W, int B>
BBW_SOLVE_INLINE void backward_columns(const double* Ls, int nscol, int nsrow, const int* r,
                                       const double* Y, double* Ys, int j0) {
  constexpr int NV = W / kLanes;
  V acc[B][NV];
  for (int q = 0; q < B; ++q)
    for (int v = 0; v < NV; ++v) acc[q][v] = zero();
  const double* Lb = Ls + std::size_t(j0) * nsrow;
  auto add_row = [&](int t, const double* yr) BBW_SOLVE_INLINE_LAMBDA {
    V yv[NV];
    for (int v = 0; v < NV; ++v) yv[v] = load(yr + v * kLanes);
    for (int q = 0; q < B; ++q) {
      const V a = set1(Lb[std::size_t(q) * nsrow + t]);
      for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
    }
  };
  for (int t = j0 + B; t < nscol; ++t) add_row(t, Ys + std::size_t(t) * S);
  for (int t = nscol; t < nsrow; ++t) add_row(t, Y + std::size_t(r[t - nscol]) * S);
  for (int q = B - 1; q >= 0; --q) {
    double* yq = Ys + std::size_t(j0 + q) * S;
    V t[NV];
    for (int v = 0; v < NV; ++v) t[v] = sub(load(yq + v * kLanes), acc[q][v]);
    for (int p = q + 1; p < B; ++p) {
      const V a = set1(Lb[std::size_t(q) * nsrow + j0 + p]);
      const double* yp = Ys + std::size_t(j0 + p) * S;
      for (int v = 0; v < NV; ++v) t[v] = fnmadd(a, load(yp + v * kLanes), t[v]);
    }
    const V d = set1(1.0 / Lb[std::size_t(q) * nsrow + j0 + q]);
    for (int v = 0; v < NV; ++v) store(yq + v * kLanes, mul(t[v], d));
  }
}

// Forward sweep (L y = b) over supernodes: all of them in order, or the `count` of
// `list` (ascending, so each after its descendants). `rows` is the array of row indices
// the rows below each supernode are scattered to (L.rows, or a copy that sends some of
// them to buffer rows past n).
template <int S, int W = chunk_width<S>()>
BBW_SOLVE_INLINE void forward_sweep(const SupernodalFactor& L, const int* rows, const int* list,
                                    int count, double* __restrict Y, int cb = 0, int ce = S) {
  constexpr int B = kMaxBlock;
  // In each supernode its own rows first (in order, each needs the earlier ones), then the
  // rows below it.
  for (int at = 0; at < count; ++at) {
    const int s = list ? list[at] : at;
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const int nb = nsrow - nscol;
    const double* Ls = L.x + L.px[s];
    const int* r = rows + L.pi[s] + nscol;
    for (int c0 = cb; c0 < ce; c0 += W) {
      double* Yc = Y + c0;
      double* Ys = Yc + std::size_t(k1) * S;
      int i = 0;
      for (; i + B <= nscol; i += B) forward_own_rows<S, W, B>(Ls, nsrow, Ys, i);
      for (; i < nscol; ++i) forward_own_rows<S, W, 1>(Ls, nsrow, Ys, i);
      i = 0;
      for (; i + B <= nb; i += B) forward_rows_below<S, W, B>(Ls, nscol, nsrow, r, Yc, Ys, i);
      for (; i < nb; ++i) forward_rows_below<S, W, 1>(Ls, nscol, nsrow, r, Yc, Ys, i);
    }
  }
}

// Backward sweep (L^T x = y) over the same supernodes in reverse; in each, its columns
// from the last (each needs the later ones), the leftover columns of a partial block first.
template <int S, int W = chunk_width<S>()>
BBW_SOLVE_INLINE void backward_sweep(const SupernodalFactor& L, const int* list, int count,
                                     double* __restrict Y, int cb = 0, int ce = S) {
  constexpr int B = kMaxBlock;
  for (int at = count - 1; at >= 0; --at) {
    const int s = list ? list[at] : at;
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const double* Ls = L.x + L.px[s];
    const int* r = L.rows + L.pi[s] + nscol;
    for (int c0 = cb; c0 < ce; c0 += W) {
      double* Yc = Y + c0;
      double* Ys = Yc + std::size_t(k1) * S;
      int j = nscol;
      for (const int full = nscol - nscol % B; j > full; --j)
        backward_columns<S, W, 1>(Ls, nscol, nsrow, r, Yc, Ys, j - 1);
      for (; j > 0; j -= B) backward_columns<S, W, B>(Ls, nscol, nsrow, r, Yc, Ys, j - B);
    }
  }
}

template <int S>
BBW_SOLVE_INLINE void solve_body(const SupernodalFactor& L, double* __restrict Y) {
  static_assert(S % kLanes == 0, "a row is a whole number of vectors");
  forward_sweep<S>(L, L.rows, nullptr, L.nsuper, Y);
  backward_sweep<S>(L, nullptr, L.nsuper, Y);
}

// One sweep over a list of supernodes (forward with the scatter rows `rows`, or
// backward) for a solve split by SolvePlan, on the columns [cb, ce) of each row (multiples
// of kLanes; the whole row, or a part carried kLanes at a time). False for a width it has
// no body for.
bool sweep(const SupernodalFactor& L, bool forward, const int* rows, const int* list,
           int count, double* Y, int width, int cb, int ce) {
  const bool whole = cb == 0 && ce == width;
  switch (width) {
#define BBW_SWEEP_CASE(S)                                           \
  case S:                                                           \
    if (whole && forward)                                           \
      forward_sweep<S>(L, rows, list, count, Y);                    \
    else if (whole)                                                 \
      backward_sweep<S>(L, list, count, Y);                         \
    else if (forward)                                               \
      forward_sweep<S, kLanes>(L, rows, list, count, Y, cb, ce);    \
    else                                                            \
      backward_sweep<S, kLanes>(L, list, count, Y, cb, ce);         \
    return true;
    BBW_SWEEP_CASE(8)
    BBW_SWEEP_CASE(16)
    BBW_SWEEP_CASE(24)
    BBW_SWEEP_CASE(32)
#undef BBW_SWEEP_CASE
  }
  return false;
}

// The entry point of this instruction set: the row width as a template argument, so every
// loop over a row has a constant trip count. Returns false for a width it has no body for.
bool solve(const SupernodalFactor& L, double* Y, int width) {
  switch (width) {
    case 8:
      solve_body<8>(L, Y);
      return true;
    case 16:
      solve_body<16>(L, Y);
      return true;
    case 24:
      solve_body<24>(L, Y);
      return true;
    case 32:
      solve_body<32>(L, Y);
      return true;
  }
  return false;
}
