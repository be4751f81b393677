// Top-k truncation, LBS (exact and fixed-k, float and double, 2D and 3D), DQS against a
// straightforward implementation of Kavan et al.'s Algorithm 1, and the 2D depth order.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "bbw/error.hpp"
#include "bbw/skinning.hpp"

namespace {

using bbw::Pose;

Eigen::MatrixXd random_weights(int n, int m, unsigned seed, double zero_fraction = 0.3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd W(n, m);
  for (int v = 0; v < n; ++v) {
    for (int j = 0; j < m; ++j) W(v, j) = u(rng) < zero_fraction ? 0.0 : u(rng);
    if (W.row(v).sum() == 0.0) W(v, v % m) = 1.0;
    W.row(v) /= W.row(v).sum();
  }
  return W;
}

Pose random_affine(int m, unsigned seed, bool rigid) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pose T(m);
  for (int j = 0; j < m; ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    Eigen::Affine3d A = Eigen::Translation3d(u(rng), u(rng), u(rng)) *
                        Eigen::AngleAxisd(3.0 * u(rng), axis);  // angles up to ~170 deg
    if (!rigid) A.linear() *= Eigen::Vector3d(1.0 + 0.3 * u(rng), 1.0, 0.8).asDiagonal();
    T[j] = A;
  }
  return T;
}

Pose random_planar(int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pose T(m);
  for (int j = 0; j < m; ++j)
    T[j] = Eigen::Translation3d(u(rng), u(rng), 0.0) *
           Eigen::AngleAxisd(3.1 * u(rng), Eigen::Vector3d::UnitZ());
  return T;
}

// Dense reference: U = sum_j W(:,j) .* (A_j V).
Eigen::MatrixXd dense_lbs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T) {
  const int dim = static_cast<int>(V.cols());
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(V.rows(), dim);
  for (int j = 0; j < W.cols(); ++j) {
    const Eigen::MatrixXd A = T[j].matrix().topLeftCorner(dim, dim);
    const Eigen::VectorXd t = T[j].translation().head(dim);
    const Eigen::MatrixXd TV = (V * A.transpose()).rowwise() + t.transpose();
    U += W.col(j).asDiagonal() * TV;
  }
  return U;
}

// --- A straightforward dual quaternion class and Kavan et al. 2008, Algorithm 1 ----------
struct DualQuat {
  Eigen::Quaterniond r, d;  // real and dual parts
};
Eigen::Quaterniond qscale(const Eigen::Quaterniond& q, double s) {
  return Eigen::Quaterniond(s * q.w(), s * q.x(), s * q.y(), s * q.z());
}
Eigen::Quaterniond qadd(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::Quaterniond(a.w() + b.w(), a.x() + b.x(), a.y() + b.y(), a.z() + b.z());
}
DualQuat to_dual(const Eigen::Affine3d& A) {
  DualQuat q;
  q.r = Eigen::Quaterniond(A.linear());
  q.r.normalize();
  const Eigen::Vector3d t = A.translation();
  q.d = qscale(Eigen::Quaterniond(0.0, t.x(), t.y(), t.z()) * q.r, 0.5);
  return q;
}
Eigen::MatrixXd reference_dqs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T) {
  std::vector<DualQuat> Q;
  for (int j = 0; j < W.cols(); ++j) Q.push_back(to_dual(T[j]));
  Eigen::MatrixXd U(V.rows(), V.cols());
  for (int v = 0; v < V.rows(); ++v) {
    int pivot;
    W.row(v).maxCoeff(&pivot);
    Eigen::Quaterniond b0(0, 0, 0, 0), be(0, 0, 0, 0);
    for (int j = 0; j < W.cols(); ++j) {
      if (W(v, j) == 0.0) continue;
      const double s = Q[j].r.coeffs().dot(Q[pivot].r.coeffs()) < 0.0 ? -1.0 : 1.0;
      b0 = qadd(b0, qscale(Q[j].r, s * W(v, j)));
      be = qadd(be, qscale(Q[j].d, s * W(v, j)));
    }
    const double nrm = b0.norm();
    const Eigen::Quaterniond c0 = qscale(b0, 1.0 / nrm), ce = qscale(be, 1.0 / nrm);
    const Eigen::Vector3d v0 = c0.vec(), ve = ce.vec();
    const double a0 = c0.w(), ae = ce.w();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    p.head(V.cols()) = V.row(v).transpose();
    const Eigen::Vector3d out =
        p + 2.0 * v0.cross(v0.cross(p) + a0 * p) + 2.0 * (a0 * ve - ae * v0 + v0.cross(ve));
    U.row(v) = out.head(V.cols()).transpose();
  }
  return U;
}

Eigen::MatrixXd random_points(int n, int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  Eigen::MatrixXd V(n, dim);
  for (int i = 0; i < V.size(); ++i) V.data()[i] = u(rng);
  return V;
}

// --------------------------------------------------------------------------------------

TEST(PoseTopK, RowsSumToOneSortedAndDeviationExact) {
  const Eigen::MatrixXd W = random_weights(300, 9, 1);
  for (int k : {1, 2, 4, 8, 9, 12}) {
    const bbw::TopK t = bbw::truncate_top_k(W, k);
    ASSERT_EQ(t.J.rows(), 300);
    ASSERT_EQ(t.J.cols(), k);
    double dev = 0.0;
    for (int v = 0; v < 300; ++v) {
      EXPECT_NEAR(t.W.row(v).sum(), 1.0, 1e-14);
      Eigen::VectorXd full = Eigen::VectorXd::Zero(9);
      for (int s = 0; s < k; ++s) {
        if (t.J(v, s) < 0) {
          EXPECT_EQ(t.W(v, s), 0.0);
          continue;
        }
        EXPECT_GT(t.W(v, s), 0.0);
        if (s > 0 && t.J(v, s - 1) >= 0) {
          EXPECT_GE(t.W(v, s - 1), t.W(v, s));
        }
        full(t.J(v, s)) = t.W(v, s);
      }
      // Independent: subtract the (k+1)-th largest, clip, renormalise.
      std::vector<double> w(W.row(v).data(), W.row(v).data() + 0);
      Eigen::VectorXd row = W.row(v).transpose();
      std::vector<double> sorted(row.data(), row.data() + 9);
      std::sort(sorted.rbegin(), sorted.rend());
      const double th = k < 9 ? sorted[k] : 0.0;
      Eigen::VectorXd ref = (row.array() - th).max(0.0);
      ref /= ref.sum();
      EXPECT_LE((ref - full).cwiseAbs().maxCoeff(), 1e-14) << "vertex " << v << " k " << k;
      dev = std::max(dev, (row - full).cwiseAbs().maxCoeff());
    }
    EXPECT_NEAR(t.max_deviation, dev, 1e-15);
    if (k >= 9) {
      EXPECT_LE(t.max_deviation, 1e-15);
    }
  }
}

TEST(PoseTopK, TiesFewNonZerosAndErrors) {
  Eigen::MatrixXd W(4, 5);
  W << 0.4, 0.2, 0.2, 0.2, 0.0,     // tie at the boundary for k = 2: both 0.2s drop out
      0.0, 0.0, 1.0, 0.0, 0.0,      // one non-zero
      0.25, 0.25, 0.25, 0.25, 0.0,  // all equal beyond k: first k kept, equal weights
      0.5, 0.0, 0.5, 0.0, 0.0;
  const bbw::TopK t = bbw::truncate_top_k(W, 2);
  EXPECT_EQ(t.J(0, 0), 0);
  EXPECT_EQ(t.W(0, 0), 1.0);
  EXPECT_EQ(t.J(0, 1), -1);
  EXPECT_EQ(t.J(1, 0), 2);
  EXPECT_EQ(t.J(1, 1), -1);
  EXPECT_EQ(t.W(1, 1), 0.0);
  EXPECT_EQ(t.J(2, 0), 0);
  EXPECT_EQ(t.J(2, 1), 1);
  EXPECT_EQ(t.W(2, 0), 0.5);
  EXPECT_EQ(t.J(3, 0), 0);  // tie inside the top k: lower index first
  EXPECT_EQ(t.J(3, 1), 2);
  EXPECT_EQ(t.W(3, 1), 0.5);
  EXPECT_NEAR(t.max_deviation, 0.6, 1e-15);  // row 0: 0.4 -> 1
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(2, 3);
  Z(0, 0) = 1.0;
  try {
    (void)bbw::truncate_top_k(Z, 2);
    FAIL();
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)bbw::truncate_top_k(W, 0), bbw::InvalidInput);
}

TEST(PoseTopK, Continuous) {
  // A small change of W gives a change of the truncated weights of the same order, even
  // when the order of the k-th and (k+1)-th weights swaps.
  Eigen::MatrixXd W(1, 5);
  W << 0.3, 0.25, 0.2, 0.15 + 1e-9, 0.15 - 1e-9;
  Eigen::MatrixXd W2 = W;
  W2(0, 3) = 0.15 - 1e-9;
  W2(0, 4) = 0.15 + 1e-9;  // handles 3 and 4 swap places at the boundary of the top 4
  auto dense = [](const bbw::TopK& t) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(5);
    for (int s = 0; s < t.J.cols(); ++s)
      if (t.J(0, s) >= 0) d(t.J(0, s)) = t.W(0, s);
    return d;
  };
  const Eigen::VectorXd a = dense(bbw::truncate_top_k(W, 4)), b = dense(bbw::truncate_top_k(W2, 4));
  EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-8);
  // Random perturbations: Lipschitz-like behaviour.
  const Eigen::MatrixXd R = random_weights(200, 8, 7, 0.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1e-7, 1e-7);
  Eigen::MatrixXd R2 = R;
  for (int i = 0; i < R2.size(); ++i) R2.data()[i] = std::max(0.0, R2.data()[i] + u(rng));
  const bbw::TopK t1 = bbw::truncate_top_k(R, 4), t2 = bbw::truncate_top_k(R2, 4);
  for (int v = 0; v < 200; ++v) {
    Eigen::VectorXd d1 = Eigen::VectorXd::Zero(8), d2 = Eigen::VectorXd::Zero(8);
    for (int s = 0; s < 4; ++s) {
      if (t1.J(v, s) >= 0) d1(t1.J(v, s)) = t1.W(v, s);
      if (t2.J(v, s) >= 0) d2(t2.J(v, s)) = t2.W(v, s);
    }
    EXPECT_LE((d1 - d2).cwiseAbs().maxCoeff(), 1e-4) << "vertex " << v;
  }
}

TEST(PoseLbs, ExactPathMatchesDense2D3D) {
  for (int dim : {2, 3}) {
    const Eigen::MatrixXd V = random_points(20000, dim, 11);  // several blocks
    const Eigen::MatrixXd W = random_weights(20000, 7, 12);
    const Pose T = random_affine(7, 13, /*rigid=*/false);
    const Eigen::MatrixXd ref = dense_lbs(V, W, T);
    Eigen::MatrixXd U1, U2;
    bbw::lbs(V, bbw::sparse_influences(W), T, U1, 1);
    bbw::lbs(V, bbw::sparse_influences(W), T, U2, 2);
    EXPECT_LE((U1 - ref).cwiseAbs().maxCoeff(), 1e-12) << "dim " << dim;
    EXPECT_EQ((U1 - U2).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_LE((bbw::lbs(V, W, T) - ref).cwiseAbs().maxCoeff(), 1e-12);
    // Fixed-k with k = m keeps everything: equals the exact path (double) ...
    const bbw::TopK all = bbw::truncate_top_k(W, 7);
    const auto Id = bbw::fixed_influences<double>(all, 7);
    bbw::PointsT<double> Ud;
    bbw::lbs(bbw::PointsT<double>(V), Id, T, Ud, 2);
    EXPECT_LE((Eigen::MatrixXd(Ud) - ref).cwiseAbs().maxCoeff(), 1e-12);
    // ... and in float to float precision.
    const auto If = bbw::fixed_influences<float>(all, 7);
    bbw::PointsT<float> Uf;
    bbw::lbs(bbw::PointsT<float>(V.cast<float>()), If, T, Uf, 2);
    EXPECT_LE((Uf.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-4);
    // Truncated to 4 (compile-time kernel) and 3 (generic): equals dense LBS of the
    // truncated weights.
    for (int k : {3, 4}) {
      const bbw::TopK t = bbw::truncate_top_k(W, k);
      Eigen::MatrixXd Wt = Eigen::MatrixXd::Zero(W.rows(), 7);
      for (int v = 0; v < W.rows(); ++v)
        for (int s = 0; s < k; ++s)
          if (t.J(v, s) >= 0) Wt(v, t.J(v, s)) = t.W(v, s);
      bbw::PointsT<double> Uk;
      bbw::lbs(bbw::PointsT<double>(V), bbw::fixed_influences<double>(t, 7), T, Uk, 2);
      EXPECT_LE((Eigen::MatrixXd(Uk) - dense_lbs(V, Wt, T)).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(PoseLbs, SizeErrors) {
  const Eigen::MatrixXd V = random_points(10, 3, 1);
  const Eigen::MatrixXd W = random_weights(9, 3, 2);
  EXPECT_THROW((void)bbw::lbs(V, W, random_affine(3, 1, true)), bbw::InvalidInput);
  EXPECT_THROW((void)bbw::lbs(V.topRows(9), W, random_affine(2, 1, true)), bbw::InvalidInput);
  // A fixed-k index beyond the handles is caught before it is used.
  auto I = bbw::fixed_influences<float>(bbw::truncate_top_k(W, 2), 3);
  I.J[7] = 3;
  bbw::PointsT<float> U;
  EXPECT_THROW(
      bbw::lbs(bbw::PointsT<float>(V.topRows(9).cast<float>()), I, random_affine(3, 1, true), U),
      bbw::InvalidInput);
  EXPECT_THROW(
      bbw::dqs(bbw::PointsT<float>(V.topRows(9).cast<float>()), I, random_affine(3, 1, true), U),
      bbw::InvalidInput);
}

TEST(PoseDqs, MatchesKavanReference3D) {
  const Eigen::MatrixXd V = random_points(20000, 3, 21);
  const Eigen::MatrixXd W = random_weights(20000, 6, 22);
  Pose T = random_affine(6, 23, /*rigid=*/true);
  // Rotations by +170 and -170 degrees about z: their quaternions (w >= 0) are nearly
  // antipodal, so blending them needs the sign alignment.
  T[0] = Eigen::Translation3d(0.1, 0.2, 0.3) *
         Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d::UnitZ());
  T[1] = Eigen::AngleAxisd(-170 * M_PI / 180, Eigen::Vector3d::UnitZ());
  const Eigen::MatrixXd ref = reference_dqs(V, W, T);
  // Antipodality matters here: some pairs of handle rotations have negative dot products.
  int negative = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b)
      negative += Eigen::Quaterniond(T[a].linear())
                      .coeffs()
                      .dot(Eigen::Quaterniond(T[b].linear()).coeffs()) < 0.0;
  EXPECT_GT(negative, 0);
  {
    // Half and half between +170 and -170 degrees: the short way round is 180 degrees.
    Eigen::MatrixXd W2 = Eigen::MatrixXd::Zero(1, 6);
    W2(0, 0) = 0.6;
    W2(0, 1) = 0.4;
    Pose T2 = T;
    T2[0] = Eigen::AngleAxisd(170 * M_PI / 180, Eigen::Vector3d::UnitZ());
    const Eigen::MatrixXd x = (Eigen::MatrixXd(1, 3) << 1.0, 0.0, 0.0).finished();
    const Eigen::MatrixXd y = bbw::dqs(x, W2, T2);
    // Sign-aligned blend 0.6 q(170) + 0.4 (-q(-170)) = (0.2 cos 85, 0, 0, sin 85): close
    // to 180 degrees (the long way round would be near 0 degrees).
    const double h = 85 * M_PI / 180, angle = 2.0 * std::atan2(std::sin(h), 0.2 * std::cos(h));
    EXPECT_NEAR(y(0, 0), std::cos(angle), 1e-12);
    EXPECT_NEAR(y(0, 1), std::sin(angle), 1e-12);
    EXPECT_LT(y(0, 0), -0.99);
  }
  Eigen::MatrixXd U;
  bbw::dqs(V, bbw::sparse_influences(W), T, U, 2);
  EXPECT_LE((U - ref).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((bbw::dqs(V, W, T, 1) - ref).cwiseAbs().maxCoeff(), 1e-12);
  bbw::PointsT<double> Ud;
  bbw::dqs(bbw::PointsT<double>(V), bbw::fixed_influences<double>(bbw::truncate_top_k(W, 6), 6), T,
           Ud, 2);
  EXPECT_LE((Eigen::MatrixXd(Ud) - ref).cwiseAbs().maxCoeff(), 1e-12);
  bbw::PointsT<float> Uf;
  bbw::dqs(bbw::PointsT<float>(V.cast<float>()),
           bbw::fixed_influences<float>(bbw::truncate_top_k(W, 6), 6), T, Uf, 2);
  EXPECT_LE((Uf.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-4);
  // A vertex with one handle moves rigidly with it; DQS of rigid motions equal to one
  // another is that motion.
  Pose same(6, T[2]);
  EXPECT_LE((bbw::dqs(V, W, same) - dense_lbs(V, W, same)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PoseDqs, MatchesKavanReference2DAndRejectsScale) {
  const Eigen::MatrixXd V = random_points(5000, 2, 31);
  const Eigen::MatrixXd W = random_weights(5000, 5, 32);
  const Pose T = random_planar(5, 33);
  EXPECT_LE((bbw::dqs(V, W, T) - reference_dqs(V, W, T)).cwiseAbs().maxCoeff(), 1e-12);
  Pose S = random_affine(5, 34, /*rigid=*/true);
  S[3].linear() *= 1.5;  // uniform scale: not rigid
  try {
    (void)bbw::dqs(random_points(10, 3, 1), random_weights(10, 5, 2), S);
    FAIL();
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("handle 3"), std::string::npos) << e.what();
  }
  S[3] = Eigen::Affine3d(Eigen::Scaling(1.0, 1.0, -1.0));  // reflection
  EXPECT_THROW((void)bbw::dqs(random_points(10, 3, 1), random_weights(10, 5, 2), S),
               bbw::InvalidInput);
}

TEST(PoseDepth, BlendedDepthAndStableOrder) {
  Eigen::MatrixXd W(4, 2);
  W << 1, 0, 0.5, 0.5, 0, 1, 0, 1;
  Eigen::VectorXd d(2);
  d << 0.0, 2.0;
  const Eigen::VectorXd vd = bbw::vertex_depth(W, d);
  EXPECT_EQ(vd(1), 1.0);
  Eigen::MatrixXi F(4, 3);
  F << 2, 3, 1,  // mean (2+2+1)/3
      0, 1, 2,   // 1
      0, 0, 1,   // 1/3
      1, 2, 0;   // 1: tie with face 1, stays after it
  const std::vector<int> order = bbw::depth_order(F, vd);
  EXPECT_EQ(order, (std::vector<int>{2, 1, 3, 0}));
  const Eigen::MatrixXi G = bbw::depth_sorted_faces(F, vd);
  EXPECT_EQ(G.row(0), F.row(2));
  EXPECT_EQ(G.row(3), F.row(0));
  EXPECT_THROW((void)bbw::vertex_depth(W, Eigen::VectorXd(3)), bbw::InvalidInput);
}

}  // namespace
