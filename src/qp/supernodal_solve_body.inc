// The supernodal solve, written once in the vector operations V, kLanes, zero, set1, load,
// store, fmadd, fnmadd, mul and sub of the namespace that includes it (see
// supernodal_solve.cpp, which includes it once per instruction set).
// Own rows i0 .. i0+B-1 of a supernode in the forward sweep: the updates from its earlier
// columns accumulated in registers (the rows are independent, so 4 x NV chains), then
// the B x B triangle at the diagonal.
template <int W, int B>
BBW_SOLVE_INLINE void forward_own_rows(const double* Ls, int nsrow, double* Ys, int i0) {
  constexpr int NV = W / kLanes;
  V acc[B][NV];
  for (int q = 0; q < B; ++q)
    for (int v = 0; v < NV; ++v) acc[q][v] = zero();
  for (int c = 0; c < i0; ++c) {
    const double* Lc = Ls + std::size_t(c) * nsrow + i0;
    const double* yc = Ys + std::size_t(c) * W;
    V yv[NV];
    for (int v = 0; v < NV; ++v) yv[v] = load(yc + v * kLanes);
    for (int q = 0; q < B; ++q) {
      const V a = set1(Lc[q]);
      for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
    }
  }
  for (int q = 0; q < B; ++q) {
    double* yq = Ys + std::size_t(i0 + q) * W;
    V t[NV];
    for (int v = 0; v < NV; ++v) t[v] = sub(load(yq + v * kLanes), acc[q][v]);
    for (int p = 0; p < q; ++p) {
      const V a = set1(Ls[std::size_t(i0 + p) * nsrow + i0 + q]);
      const double* yp = Ys + std::size_t(i0 + p) * W;
      for (int v = 0; v < NV; ++v) t[v] = fnmadd(a, load(yp + v * kLanes), t[v]);
    }
    const V d = set1(1.0 / Ls[std::size_t(i0 + q) * nsrow + i0 + q]);
    for (int v = 0; v < NV; ++v) store(yq + v * kLanes, mul(t[v], d));
  }
}

// Rows below a supernode's columns in the forward sweep, kBlock at a time: each row's
// update from every column of the supernode accumulated in registers.
template <int W, int B>
BBW_SOLVE_INLINE void forward_rows_below(const double* Ls, int nscol, int nsrow, const int* r,
                                         double* Y, const double* Ys, int i) {
  constexpr int NV = W / kLanes;
  V acc[B][NV];
  for (int q = 0; q < B; ++q)
    for (int v = 0; v < NV; ++v) acc[q][v] = zero();
  for (int j = 0; j < nscol; ++j) {
    const double* Lij = Ls + std::size_t(j) * nsrow + nscol + i;
    const double* yj = Ys + std::size_t(j) * W;
    V yv[NV];
    for (int v = 0; v < NV; ++v) yv[v] = load(yj + v * kLanes);
    for (int q = 0; q < B; ++q) {
      const V a = set1(Lij[q]);
      for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
    }
  }
  for (int q = 0; q < B; ++q) {
    double* yr = Y + std::size_t(r[i + q]) * W;
    for (int v = 0; v < NV; ++v) store(yr + v * kLanes, sub(load(yr + v * kLanes), acc[q][v]));
  }
}

// Columns j0 .. j0+B-1 of a supernode in the backward sweep: the products with every
// later row (its own rows above the block, then the rows below the supernode), B columns
// a pass so each row is loaded once for B of them, then the B x B triangle.
template <int W, int B>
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
  for (int t = j0 + B; t < nscol; ++t) add_row(t, Ys + std::size_t(t) * W);
  for (int t = nscol; t < nsrow; ++t) add_row(t, Y + std::size_t(r[t - nscol]) * W);
  for (int q = B - 1; q >= 0; --q) {
    double* yq = Ys + std::size_t(j0 + q) * W;
    V t[NV];
    for (int v = 0; v < NV; ++v) t[v] = sub(load(yq + v * kLanes), acc[q][v]);
    for (int p = q + 1; p < B; ++p) {
      const V a = set1(Lb[std::size_t(q) * nsrow + j0 + p]);
      const double* yp = Ys + std::size_t(j0 + p) * W;
      for (int v = 0; v < NV; ++v) t[v] = fnmadd(a, load(yp + v * kLanes), t[v]);
    }
    const V d = set1(1.0 / Lb[std::size_t(q) * nsrow + j0 + q]);
    for (int v = 0; v < NV; ++v) store(yq + v * kLanes, mul(t[v], d));
  }
}

template <int W>
BBW_SOLVE_INLINE void solve_body(const SupernodalFactor& L, double* __restrict Y) {
  static_assert(W % kLanes == 0, "a row is a whole number of vectors");
  // Forward: L y = b, supernodes in order; in each, its own rows first (in order, each
  // needs the earlier ones), then the rows below it.
  for (int s = 0; s < L.nsuper; ++s) {
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const int nb = nsrow - nscol;
    const double* Ls = L.x + L.px[s];
    const int* r = L.rows + L.pi[s] + nscol;
    double* Ys = Y + std::size_t(k1) * W;
    int i = 0;
    for (; i + kBlock <= nscol; i += kBlock) forward_own_rows<W, kBlock>(Ls, nsrow, Ys, i);
    for (; i < nscol; ++i) forward_own_rows<W, 1>(Ls, nsrow, Ys, i);
    i = 0;
    for (; i + kBlock <= nb; i += kBlock)
      forward_rows_below<W, kBlock>(Ls, nscol, nsrow, r, Y, Ys, i);
    for (; i < nb; ++i) forward_rows_below<W, 1>(Ls, nscol, nsrow, r, Y, Ys, i);
  }
  // Backward: L^T x = y, supernodes in reverse; in each, its columns from the last (each
  // needs the later ones), the leftover columns of a partial block first.
  for (int s = L.nsuper - 1; s >= 0; --s) {
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const double* Ls = L.x + L.px[s];
    const int* r = L.rows + L.pi[s] + nscol;
    double* Ys = Y + std::size_t(k1) * W;
    int j = nscol;
    for (const int full = nscol - nscol % kBlock; j > full; --j)
      backward_columns<W, 1>(Ls, nscol, nsrow, r, Y, Ys, j - 1);
    for (; j > 0; j -= kBlock) backward_columns<W, kBlock>(Ls, nscol, nsrow, r, Y, Ys, j - kBlock);
  }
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
