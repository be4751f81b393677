// The fixed-k skinning kernels, each of them (portable and, where the CPU has them, AVX2 +
// FMA and AVX-512) against a scalar double reference computed from the same float inputs: 2D and
// 3D, k = 1 to 12 (4 and 8 have compile-time kernels), vertex counts that are not multiples of 4, 8
// or 16, several blocks and threads, empty slots, ties and nearly antipodal handles; 32
// handles (AVX-512 with k = 4 takes its register-table kernels, all 32 entries used) and 40
// (its row kernel).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/skinning.hpp"
#include "pose/skinning_kernels.hpp"

namespace {

using bbw::Pose;
using bbw::detail::SkinKernel;

// The kernels this CPU can run (each test below runs all of them; Avx512IsTestedHere says
// when the AVX-512 ones are skipped).
std::vector<SkinKernel> kernels() {
  std::vector<SkinKernel> ks{SkinKernel::portable};
  if (bbw::detail::skin_avx2_available()) ks.push_back(SkinKernel::avx2);
  if (bbw::detail::skin_avx512_available()) ks.push_back(SkinKernel::avx512);
  return ks;
}
const char* name(SkinKernel k) {
  return k == SkinKernel::avx512 ? "avx512" : k == SkinKernel::avx2 ? "avx2" : "portable";
}
// The best kernel for float on this CPU, the one automatic must pick.
SkinKernel best_kernel() {
  return bbw::detail::skin_avx512_available() ? SkinKernel::avx512
         : bbw::detail::skin_avx2_available() ? SkinKernel::avx2
                                              : SkinKernel::portable;
}

// Random influences over m handles: repeated handles allowed, some empty slots (index 0,
// weight 0) and every 17th vertex with two equal largest weights.
template <class S>
bbw::FixedInfluences<S> random_influences(long n, int k, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> hj(0, m - 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  bbw::FixedInfluences<S> I;
  I.k = k;
  I.num_handles = m;
  I.J.resize(static_cast<size_t>(n) * k);
  I.W.resize(static_cast<size_t>(n) * k);
  for (long v = 0; v < n; ++v) {
    std::vector<double> w(k);
    double sum = 0.0;
    for (int s = 0; s < k; ++s) {
      const bool empty = s > 0 && u(rng) < 0.15;
      I.J[v * k + s] = empty ? 0 : static_cast<std::uint16_t>(hj(rng));
      w[s] = empty ? 0.0 : 0.05 + u(rng);
      sum += w[s];
    }
    if (v % 17 == 0 && k >= 2) {
      sum += 4.0 - w[0] - w[k - 1];
      w[0] = w[k - 1] = 2.0;  // a tie for the largest weight: the first is the pivot
    }
    for (int s = 0; s < k; ++s) I.W[v * k + s] = static_cast<S>(w[s] / sum);
  }
  return I;
}

template <class S>
bbw::PointsT<S> random_positions(long n, int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  bbw::PointsT<S> V(n, dim);
  for (Eigen::Index i = 0; i < V.size(); ++i) V.data()[i] = static_cast<S>(u(rng));
  return V;
}

// Rigid (for DQS) or with scale and shear (LBS); planar for 2D. Handles 0 and 1 rotate by
// +170 and -170 degrees about one axis: nearly antipodal quaternions.
Pose random_pose(int m, int dim, bool rigid, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pose T(m);
  for (int j = 0; j < m; ++j) {
    Eigen::Vector3d axis =
        dim == 3 ? Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized() : Eigen::Vector3d::UnitZ();
    double angle = 3.0 * u(rng);
    if (j < 2) {
      axis = dim == 3 ? Eigen::Vector3d(1.0 / 3, 2.0 / 3, 2.0 / 3) : Eigen::Vector3d::UnitZ();
      angle = (j == 0 ? 170.0 : -170.0) * M_PI / 180.0;
    }
    const Eigen::Vector3d t(u(rng), u(rng), dim == 3 ? u(rng) : 0.0);
    Eigen::Affine3d A = Eigen::Translation3d(t) * Eigen::AngleAxisd(angle, axis);
    if (!rigid) {
      Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
      S(0, 0) = 1.0 + 0.3 * u(rng);
      S(1, 0) = 0.2 * u(rng);
      if (dim == 3) S(2, 1) = 0.2 * u(rng);
      A.linear() = A.linear() * S;
    }
    T[j] = A;
  }
  return T;
}

// Scalar double references on the float inputs.
template <class S>
Eigen::MatrixXd reference_lbs(const bbw::PointsT<S>& V, const bbw::FixedInfluences<S>& I,
                              const Pose& T) {
  const int dim = static_cast<int>(V.cols());
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(V.rows(), dim);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int c = 0; c < dim; ++c) x(c) = V(v, c);
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    for (int s = 0; s < I.k; ++s) y += double(I.W[v * I.k + s]) * (T[I.J[v * I.k + s]] * x);
    U.row(v) = y.head(dim).transpose();
  }
  return U;
}

template <class S>
Eigen::MatrixXd reference_dqs(const bbw::PointsT<S>& V, const bbw::FixedInfluences<S>& I,
                              const Pose& T) {
  const int dim = static_cast<int>(V.cols());
  std::vector<Eigen::Quaterniond> r(T.size()), d(T.size());
  for (size_t j = 0; j < T.size(); ++j) {
    r[j] = Eigen::Quaterniond(T[j].linear());
    r[j].normalize();
    const Eigen::Vector3d t = T[j].translation();
    const Eigen::Quaterniond e = Eigen::Quaterniond(0.0, t.x(), t.y(), t.z()) * r[j];
    d[j].coeffs() = 0.5 * e.coeffs();
  }
  Eigen::MatrixXd U(V.rows(), dim);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const std::uint16_t* j = I.J.data() + v * I.k;
    const S* w = I.W.data() + v * I.k;
    int pivot = 0;
    for (int s = 1; s < I.k; ++s)
      if (w[s] > w[pivot]) pivot = s;
    Eigen::Vector4d b0 = Eigen::Vector4d::Zero(), be = Eigen::Vector4d::Zero();
    for (int s = 0; s < I.k; ++s) {
      const double sg = r[j[s]].coeffs().dot(r[j[pivot]].coeffs()) < 0.0 ? -1.0 : 1.0;
      b0 += sg * double(w[s]) * r[j[s]].coeffs();
      be += sg * double(w[s]) * d[j[s]].coeffs();
    }
    const double nrm = b0.norm();
    const Eigen::Vector4d c0 = b0 / nrm, ce = be / nrm;  // coeffs: x y z w
    const Eigen::Vector3d q = c0.head<3>(), e = ce.head<3>();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int c = 0; c < dim; ++c) p(c) = V(v, c);
    const Eigen::Vector3d out =
        p + 2.0 * q.cross(q.cross(p) + c0.w() * p) + 2.0 * (c0.w() * e - ce.w() * q + q.cross(e));
    U.row(v) = out.head(dim).transpose();
  }
  return U;
}

template <class S>
double max_error(const bbw::PointsT<S>& U, const Eigen::MatrixXd& ref) {
  EXPECT_EQ(U.rows(), ref.rows());
  EXPECT_EQ(U.cols(), ref.cols());
  if (U.rows() != ref.rows() || U.cols() != ref.cols()) return INFINITY;
  return (U.template cast<double>() - ref).cwiseAbs().maxCoeff();
}

// Sizes: below one group, around 4, 8 and 16 (the groups of the vector kernels), and over
// several blocks of vertices with a ragged end.
const long kSizes[] = {1, 3, 5, 7, 8, 9, 15, 16, 17, 33, 8192 * 2 + 13};

// Every kernel, 2D and 3D, k = 1..12, every size, 32 handles and (k = 4, past the register
// tables) 40: within tol of the reference on 1 thread, bit for bit the same on 2. DQS: a
// rigid pose, and every fifth vertex on the nearly antipodal pair (handles 0, 1) in either
// order.
void check_against_reference(bool dual, double tol) {
  const unsigned seed = dual ? 400 : 100;
  for (SkinKernel kernel : kernels())
    for (int dim : {2, 3})
      for (int k : {1, 2, 3, 4, 5, 7, 8, 9, 12})
        for (long n : kSizes)
          for (int m : {32, 40}) {
            if (m == 40 && k != 4) continue;
            const auto V = random_positions<float>(n, dim, seed + k);
            auto I = random_influences<float>(n, k, m, seed + 100 + k);
            if (dual && k >= 2)
              for (long v = 1; v < n; v += 5) {
                I.J[v * k] = static_cast<std::uint16_t>(v % 2);
                I.J[v * k + 1] = static_cast<std::uint16_t>(1 - v % 2);
              }
            const Pose T = random_pose(m, dim, /*rigid=*/dual, seed + 200 + k);
            const Eigen::MatrixXd ref = dual ? reference_dqs(V, I, T) : reference_lbs(V, I, T);
            bbw::PointsT<float> U1, U2;
            bbw::detail::skin_fixed_with(kernel, dual, V, I, T, U1, 1);
            bbw::detail::skin_fixed_with(kernel, dual, V, I, T, U2, 2);
            EXPECT_LE(max_error(U1, ref), tol)
                << name(kernel) << " dim " << dim << " k " << k << " n " << n << " m " << m;
            EXPECT_EQ(max_error(U2, U1.cast<double>()), 0.0)
                << name(kernel) << " dim " << dim << " k " << k << " n " << n << " m " << m;
          }
}

TEST(PoseSkinKernels, LbsFloatMatchesReference) {
  check_against_reference(false, 1e-5);
}

TEST(PoseSkinKernels, DqsFloatMatchesReference) {
  check_against_reference(true, 2e-5);
}

TEST(PoseSkinKernels, DqsAlignsSignsToThePivot) {
  // Two handles whose quaternions (as Eigen gives them) have a negative dot product: the
  // blend must flip the non-pivot one. Pivot in the first or the second slot, 9 vertices
  // (a whole group of 8 and a tail) or 17 (16 and a tail), k = 2, 4, 8; for 9 or 17
  // vertices and 2 handles the x86 kernels take their signed table, for 2 vertices the
  // per-vertex dot products.
  Pose T(2);
  T[0] = Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d::UnitZ());
  T[1] = Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d(-1.0, 0.0, 0.2).normalized());
  const Eigen::Quaterniond q0(T[0].linear()), q1(T[1].linear());
  ASSERT_LT(q0.coeffs().dot(q1.coeffs()), -0.1);
  for (SkinKernel kernel : kernels())
    for (int k : {2, 4, 8})
      for (int n : {2, 9, 17}) {
        bbw::FixedInfluences<float> I;
        I.k = k;
        I.num_handles = 2;
        bbw::PointsT<float> V(n, 3);
        for (int v = 0; v < n; ++v) {
          V.row(v) << 1.0f, 0.5f * v, -0.25f;
          const bool swap = v % 2 == 1;  // the pivot (weight 0.6) in slot 1
          for (int s = 0; s < k; ++s) {
            I.J.push_back(static_cast<std::uint16_t>(s == 0 ? swap : s == 1 ? !swap : 0));
            I.W.push_back(s == 0 ? (swap ? 0.4f : 0.6f) : s == 1 ? (swap ? 0.6f : 0.4f) : 0.0f);
          }
        }
        const Eigen::MatrixXd ref = reference_dqs(V, I, T);
        // Without the alignment: blend the quaternions as they are.
        Eigen::MatrixXd unaligned(n, 3);
        for (int v = 0; v < n; ++v) {
          const double wa = v % 2 ? 0.4 : 0.6;
          Eigen::Quaterniond b;
          b.coeffs() = wa * q0.coeffs() + (1.0 - wa) * q1.coeffs();
          b.normalize();
          unaligned.row(v) = (b * V.row(v).cast<double>().transpose()).transpose();
        }
        bbw::PointsT<float> U;
        bbw::detail::skin_fixed_with(kernel, true, V, I, T, U, 1);
        EXPECT_LE(max_error(U, ref), 1e-5) << name(kernel) << " k " << k << " n " << n;
        EXPECT_GT((U.cast<double>() - unaligned).cwiseAbs().maxCoeff(), 0.1);
      }
}

TEST(PoseSkinKernels, Avx512IsTestedHere) {
  // The AVX-512 kernels are in every loop over kernels() above and below when the CPU has
  // AVX-512F; where it does not, asking for them throws and this test says it was skipped.
  const auto V = random_positions<float>(9, 3, 1);
  const auto I = random_influences<float>(9, 4, 5, 2);
  const Pose T = random_pose(5, 3, /*rigid=*/true, 3);
  bbw::PointsT<float> U;
  if (!bbw::detail::skin_avx512_available()) {
    for (bool dual : {false, true})
      EXPECT_THROW(bbw::detail::skin_fixed_with(SkinKernel::avx512, dual, V, I, T, U, 1),
                   bbw::InvalidInput);
    EXPECT_THROW(bbw::detail::stream_baseline_with(SkinKernel::avx512, V, I, U, 1),
                 bbw::InvalidInput);
    GTEST_SKIP() << "this CPU lacks AVX-512F (or AVX2/FMA): the AVX-512 kernels are not tested";
  }
  EXPECT_EQ(best_kernel(), SkinKernel::avx512);
  EXPECT_TRUE(bbw::detail::skin_avx2_available());
  for (bool dual : {false, true}) {
    bbw::detail::skin_fixed_with(SkinKernel::avx512, dual, V, I, T, U, 1);
    const Eigen::MatrixXd ref = dual ? reference_dqs(V, I, T) : reference_lbs(V, I, T);
    EXPECT_LE(max_error(U, ref), 2e-5) << "dual " << dual;
  }
}

TEST(PoseSkinKernels, KernelsAgreeAndDoubleIgnoresAvx2) {
  const long n = 8192 + 29;
  for (int dim : {2, 3}) {
    const auto V = random_positions<float>(n, dim, 7);
    const auto I = random_influences<float>(n, 4, 300, 8);  // indices above 255
    const Pose T = random_pose(300, dim, /*rigid=*/true, 9);
    bbw::PointsT<float> Ua, Up, Ux;
    for (bool dual : {false, true}) {
      bbw::detail::skin_fixed_with(SkinKernel::automatic, dual, V, I, T, Ua, 2);
      bbw::detail::skin_fixed_with(SkinKernel::portable, dual, V, I, T, Up, 2);
      EXPECT_LE(max_error(Ua, Up.cast<double>()), 2e-5) << "dim " << dim << " dual " << dual;
      // automatic picks the best kernel the CPU has; the others agree to rounding, and
      // those it lacks throw.
      bbw::detail::skin_fixed_with(best_kernel(), dual, V, I, T, Ux, 2);
      EXPECT_EQ(max_error(Ua, Ux.cast<double>()), 0.0) << name(best_kernel());
      for (SkinKernel kernel : {SkinKernel::avx2, SkinKernel::avx512}) {
        const bool have = kernel == SkinKernel::avx2 ? bbw::detail::skin_avx2_available()
                                                     : bbw::detail::skin_avx512_available();
        if (have) {
          bbw::detail::skin_fixed_with(kernel, dual, V, I, T, Ux, 2);
          EXPECT_LE(max_error(Ux, Up.cast<double>()), 2e-5) << name(kernel) << " dual " << dual;
        } else {
          EXPECT_THROW(bbw::detail::skin_fixed_with(kernel, dual, V, I, T, Ux, 2),
                       bbw::InvalidInput)
              << name(kernel);
        }
      }
      // The public functions are the automatic choice.
      bbw::PointsT<float> Upub;
      if (dual)
        bbw::dqs(V, I, T, Upub, 2);
      else
        bbw::lbs(V, I, T, Upub, 2);
      EXPECT_EQ(max_error(Upub, Ua.cast<double>()), 0.0);
    }
    // Double has the portable kernel only, whatever is asked; it matches the reference to
    // double rounding.
    const bbw::PointsT<double> Vd = V.cast<double>();
    bbw::FixedInfluences<double> Id;
    Id.k = I.k;
    Id.num_handles = I.num_handles;
    Id.J = I.J;
    Id.W.assign(I.W.begin(), I.W.end());
    for (bool dual : {false, true}) {
      bbw::PointsT<double> D1, D2;
      bbw::detail::skin_fixed_with(SkinKernel::portable, dual, Vd, Id, T, D1, 2);
      for (SkinKernel other : kernels()) {
        bbw::detail::skin_fixed_with(other, dual, Vd, Id, T, D2, 2);
        EXPECT_EQ((D1 - D2).cwiseAbs().maxCoeff(), 0.0) << name(other);
      }
      const Eigen::MatrixXd ref = dual ? reference_dqs(Vd, Id, T) : reference_lbs(Vd, Id, T);
      EXPECT_LE((Eigen::MatrixXd(D1) - ref).cwiseAbs().maxCoeff(), 1e-12) << "dual " << dual;
    }
  }
}

TEST(PoseSkinKernels, StreamBaselineEachKernel) {
  // U(v, c) = V(v, c) + sum_s W_vs + sum_s J_vs, to float rounding, for each kernel (AVX2:
  // k = 4 in 3D, with tails), indices up to 65535.
  for (SkinKernel kernel : kernels())
    for (int dim : {2, 3})
      for (int k : {3, 4})
        for (long n : {1L, 7L, 8L, 9L, 8192L * 2 + 13}) {
          const auto V = random_positions<float>(n, dim, 70);
          auto I = random_influences<float>(n, k, 65535, 71);
          bbw::PointsT<float> U;
          bbw::detail::stream_baseline_with(kernel, V, I, U, 2);
          Eigen::MatrixXd ref(n, dim);
          for (long v = 0; v < n; ++v) {
            double a = 0.0;
            for (int s = 0; s < k; ++s) a += double(I.W[v * k + s]) + double(I.J[v * k + s]);
            for (int c = 0; c < dim; ++c) ref(v, c) = double(V(v, c)) + a;
          }
          ASSERT_EQ(U.rows(), n);
          EXPECT_LE(((U.cast<double>() - ref).array().abs() / (1.0 + ref.array().abs())).maxCoeff(),
                    1e-6)
              << name(kernel) << " dim " << dim << " k " << k << " n " << n;
        }
}

TEST(PoseSkinKernels, BadIndexIsCaughtByEachKernel) {
  // One beyond the handles, one whose low 5 bits name a handle (the register-table kernels
  // look up those bits only) and the largest; in a whole group of 16 vertices and in the
  // ragged end.
  const auto V = random_positions<float>(100, 3, 1);
  const Pose T = random_pose(5, 3, /*rigid=*/true, 3);
  bbw::PointsT<float> U;
  for (int v : {57, 98})
    for (int bad : {5, 33, 65535}) {
      auto I = random_influences<float>(100, 4, 5, 2);
      I.J[4 * v + 2] = static_cast<std::uint16_t>(bad);
      for (SkinKernel kernel : kernels())
        for (bool dual : {false, true})
          EXPECT_THROW(bbw::detail::skin_fixed_with(kernel, dual, V, I, T, U, 2), bbw::InvalidInput)
              << name(kernel) << " vertex " << v << " index " << bad;
    }
}

}  // namespace
