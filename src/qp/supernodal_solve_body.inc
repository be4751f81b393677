// The supernodal solve, written once in the vector operations V, kLanes, zero, set1, load,
// store, fmadd, fnmadd, mul and sub of the namespace that includes it (see
// supernodal_solve.cpp, which includes it once per instruction set).
// y <- y * d and y <- y - a x on one row of W values.
template <int NV>
BBW_SOLVE_INLINE void row_scale(double* y, double d) {
  const V dv = set1(d);
  for (int v = 0; v < NV; ++v) store(y + v * kLanes, mul(load(y + v * kLanes), dv));
}
template <int NV>
BBW_SOLVE_INLINE void row_axpy(double* y, double a, const double* x) {
  const V av = set1(a);
  for (int v = 0; v < NV; ++v)
    store(y + v * kLanes, fnmadd(av, load(x + v * kLanes), load(y + v * kLanes)));
}

template <int C>
BBW_SOLVE_INLINE void solve_body(const SupernodalFactor& L, double* __restrict Y) {
  constexpr int W = C * kSolveChunk, NV = W / kLanes;
  // Forward: L y = b, supernodes in order.
  for (int s = 0; s < L.nsuper; ++s) {
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const int nb = nsrow - nscol;
    const double* Ls = L.x + L.px[s];
    const int* r = L.rows + L.pi[s] + nscol;
    double* Ys = Y + std::size_t(k1) * W;
    for (int j = 0; j < nscol; ++j) {
      const double* Lj = Ls + std::size_t(j) * nsrow;
      double* yj = Ys + std::size_t(j) * W;
      row_scale<NV>(yj, 1.0 / Lj[j]);
      for (int i = j + 1; i < nscol; ++i) row_axpy<NV>(Ys + std::size_t(i) * W, Lj[i], yj);
    }
    int i = 0;
    for (; i + kBlock <= nb; i += kBlock) {
      V acc[kBlock][NV];
      for (int q = 0; q < kBlock; ++q)
        for (int v = 0; v < NV; ++v) acc[q][v] = zero();
      for (int j = 0; j < nscol; ++j) {
        const double* Lij = Ls + std::size_t(j) * nsrow + nscol + i;
        const double* yj = Ys + std::size_t(j) * W;
        V yv[NV];
        for (int v = 0; v < NV; ++v) yv[v] = load(yj + v * kLanes);
        for (int q = 0; q < kBlock; ++q) {
          const V a = set1(Lij[q]);
          for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
        }
      }
      for (int q = 0; q < kBlock; ++q) {
        double* yr = Y + std::size_t(r[i + q]) * W;
        for (int v = 0; v < NV; ++v)
          store(yr + v * kLanes, sub(load(yr + v * kLanes), acc[q][v]));
      }
    }
    for (; i < nb; ++i) {
      V acc[NV];
      for (int v = 0; v < NV; ++v) acc[v] = zero();
      for (int j = 0; j < nscol; ++j) {
        const V a = set1(Ls[std::size_t(j) * nsrow + nscol + i]);
        const double* yj = Ys + std::size_t(j) * W;
        for (int v = 0; v < NV; ++v) acc[v] = fmadd(a, load(yj + v * kLanes), acc[v]);
      }
      double* yr = Y + std::size_t(r[i]) * W;
      for (int v = 0; v < NV; ++v)
        store(yr + v * kLanes, sub(load(yr + v * kLanes), acc[v]));
    }
  }
  // Backward: L^T x = y, supernodes in reverse.
  for (int s = L.nsuper - 1; s >= 0; --s) {
    const int k1 = L.super[s], nscol = L.super[s + 1] - k1, nsrow = L.pi[s + 1] - L.pi[s];
    const int nb = nsrow - nscol;
    const double* Ls = L.x + L.px[s];
    const int* r = L.rows + L.pi[s] + nscol;
    double* Ys = Y + std::size_t(k1) * W;
    int j = 0;
    for (; j + kBlock <= nscol; j += kBlock) {
      V acc[kBlock][NV];
      for (int q = 0; q < kBlock; ++q)
        for (int v = 0; v < NV; ++v) acc[q][v] = zero();
      const double* Lb = Ls + std::size_t(j) * nsrow + nscol;
      for (int i = 0; i < nb; ++i) {
        const double* yr = Y + std::size_t(r[i]) * W;
        V yv[NV];
        for (int v = 0; v < NV; ++v) yv[v] = load(yr + v * kLanes);
        for (int q = 0; q < kBlock; ++q) {
          const V a = set1(Lb[std::size_t(q) * nsrow + i]);
          for (int v = 0; v < NV; ++v) acc[q][v] = fmadd(a, yv[v], acc[q][v]);
        }
      }
      for (int q = 0; q < kBlock; ++q) {
        double* yj = Ys + std::size_t(j + q) * W;
        for (int v = 0; v < NV; ++v)
          store(yj + v * kLanes, sub(load(yj + v * kLanes), acc[q][v]));
      }
    }
    for (; j < nscol; ++j) {
      V acc[NV];
      for (int v = 0; v < NV; ++v) acc[v] = zero();
      const double* Lb = Ls + std::size_t(j) * nsrow + nscol;
      for (int i = 0; i < nb; ++i) {
        const V a = set1(Lb[i]);
        const double* yr = Y + std::size_t(r[i]) * W;
        for (int v = 0; v < NV; ++v) acc[v] = fmadd(a, load(yr + v * kLanes), acc[v]);
      }
      double* yj = Ys + std::size_t(j) * W;
      for (int v = 0; v < NV; ++v)
        store(yj + v * kLanes, sub(load(yj + v * kLanes), acc[v]));
    }
    for (int jj = nscol - 1; jj >= 0; --jj) {
      const double* Lj = Ls + std::size_t(jj) * nsrow;
      double* yj = Ys + std::size_t(jj) * W;
      for (int i = jj + 1; i < nscol; ++i) row_axpy<NV>(yj, Lj[i], Ys + std::size_t(i) * W);
      row_scale<NV>(yj, 1.0 / Lj[jj]);
    }
  }
}

// The entry point of this instruction set: chunks of right-hand sides as a template
// argument, so every loop over a row has a constant trip count.
void solve(const SupernodalFactor& L, double* Y, int chunks) {
  switch (chunks) {
    case 1: solve_body<1>(L, Y); break;
    case 2: solve_body<2>(L, Y); break;
    case 3: solve_body<3>(L, Y); break;
    default: solve_body<4>(L, Y); break;
  }
}
