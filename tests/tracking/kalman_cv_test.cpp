#include "safetrack/core/kalman_cv.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace safetrack {
namespace {

// A constant-velocity target is predicted exactly (no noise enters the mean), and the position
// uncertainty grows as F P F^T + Q with the white-noise-acceleration Q computed by hand.
TEST(KalmanCv, PredictsAConstantVelocityTarget) {
  CvState s;
  s.x << 1.0, 2.0, 0.5, -0.3;
  s.P = CvMatrix::Identity() * 0.01;
  for (int k = 0; k < 40; ++k) ASSERT_EQ(cv_predict(s, 0.05, 2.0), KalmanStatus::kOk);
  EXPECT_NEAR(s.x(0), 1.0 + 0.5 * 2.0, 1e-12);
  EXPECT_NEAR(s.x(1), 2.0 - 0.3 * 2.0, 1e-12);
  EXPECT_NEAR(s.x(2), 0.5, 1e-12);
  EXPECT_NEAR(s.x(3), -0.3, 1e-12);

  // One step by hand: dt = 0.1, q = 2, P = I.
  CvState one;
  ASSERT_EQ(cv_predict(one, 0.1, 2.0), KalmanStatus::kOk);
  const double pp = 1.0 + 0.01 * 1.0 + 2.0 * 0.001 / 3.0;  // 1 + dt^2 + q dt^3 / 3
  const double pv = 0.1 + 2.0 * 0.01 / 2.0;                // dt + q dt^2 / 2
  const double vv = 1.0 + 2.0 * 0.1;                       // 1 + q dt
  EXPECT_NEAR(one.P(0, 0), pp, 1e-12);
  EXPECT_NEAR(one.P(1, 1), pp, 1e-12);
  EXPECT_NEAR(one.P(0, 2), pv, 1e-12);
  EXPECT_NEAR(one.P(3, 1), pv, 1e-12);
  EXPECT_NEAR(one.P(2, 2), vv, 1e-12);
  EXPECT_NEAR(one.P(0, 1), 0.0, 1e-15);
}

// Prediction with dt <= 0 or not finite is rejected and leaves the state as it was.
TEST(KalmanCv, RejectsNonPositiveDt) {
  CvState s;
  s.x << 1.0, 2.0, 3.0, 4.0;
  const CvState before = s;
  for (const double dt : {0.0, -0.05, -1e-12, std::numeric_limits<double>::quiet_NaN(),
                          std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(cv_predict(s, dt, 1.0), KalmanStatus::kInvalidDt) << dt;
    EXPECT_EQ(s.x, before.x);
    EXPECT_EQ(s.P, before.P);
  }
}

// Ego-motion against a hand computation: the robot drives 1 m forward and turns 90 degrees left.
// A point 2 m ahead is then 1 m to the robot's right; a velocity forward points right; the
// covariance is rotated the same way (x and y swap, the cross term changes sign).
TEST(KalmanCv, EgoMotionRotatesStateAndCovarianceAsComputedByHand) {
  CvState s;
  s.x << 2.0, 0.0, 1.0, 0.0;
  s.P << 1.0, 0.5, 0.1, 0.0,  //
      0.5, 4.0, 0.0, 0.2,     //
      0.1, 0.0, 9.0, 0.3,     //
      0.0, 0.2, 0.3, 16.0;
  cv_ego_motion(s, Pose2D{1.0, 0.0, std::numbers::pi / 2});
  EXPECT_NEAR(s.x(0), 0.0, 1e-12);
  EXPECT_NEAR(s.x(1), -1.0, 1e-12);
  EXPECT_NEAR(s.x(2), 0.0, 1e-12);
  EXPECT_NEAR(s.x(3), -1.0, 1e-12);
  // R^T = [0 1; -1 0]: P_pp' = R^T P_pp R = [4 -0.5; -0.5 1], likewise the other blocks.
  CvMatrix expected;
  expected << 4.0, -0.5, 0.2, 0.0,  //
      -0.5, 1.0, 0.0, 0.1,          //
      0.2, 0.0, 16.0, -0.3,         //
      0.0, 0.1, -0.3, 9.0;
  EXPECT_TRUE(s.P.isApprox(expected, 1e-12)) << s.P;

  // A translation without rotation only moves the position.
  CvState t;
  t.x << 2.0, 1.0, 0.3, 0.4;
  const CvMatrix P0 = t.P;
  cv_ego_motion(t, Pose2D{0.5, -0.25, 0.0});
  EXPECT_NEAR(t.x(0), 1.5, 1e-12);
  EXPECT_NEAR(t.x(1), 1.25, 1e-12);
  EXPECT_NEAR(t.x(2), 0.3, 1e-12);
  EXPECT_EQ(t.P, P0);
}

// The Joseph-form update equals the textbook optimal update for the optimal gain, pulls the
// state toward the measurement and reduces the position variance.
TEST(KalmanCv, UpdateMatchesTheOptimalFormAndReducesUncertainty) {
  CvState s;
  s.x << 0.0, 0.0, 1.0, 0.0;
  s.P << 0.04, 0.01, 0.02, 0.0,  //
      0.01, 0.09, 0.0, 0.03,     //
      0.02, 0.0, 0.5, 0.0,       //
      0.0, 0.03, 0.0, 0.6;
  const Eigen::Vector2d z(0.1, -0.2);
  Eigen::Matrix2d R;
  R << 0.01, 0.002, 0.002, 0.02;
  Eigen::Matrix<double, 2, 4> H = Eigen::Matrix<double, 2, 4>::Zero();
  H(0, 0) = H(1, 1) = 1.0;
  const Eigen::Matrix2d S = H * s.P * H.transpose() + R;
  const Eigen::Matrix<double, 4, 2> K = s.P * H.transpose() * S.inverse();
  const CvVector x_ref = s.x + K * (z - H * s.x);
  const CvMatrix P_ref = (CvMatrix::Identity() - K * H) * s.P;
  const double var_before = s.P(0, 0);
  ASSERT_EQ(cv_update(s, z, R), KalmanStatus::kOk);
  EXPECT_TRUE(s.x.isApprox(x_ref, 1e-12));
  EXPECT_TRUE(s.P.isApprox(0.5 * (P_ref + P_ref.transpose()), 1e-10));
  EXPECT_LT(s.P(0, 0), var_before);
  EXPECT_TRUE(is_symmetric_positive_definite(s.P));
}

// Non-finite measurements and singular innovations are rejected; a result that overflows is
// reported as not finite; both leave the state unchanged (the tracker then resets the track).
TEST(KalmanCv, GuardsAgainstNonFiniteInputAndResults) {
  CvState s;
  s.x << 1.0, 1.0, 0.0, 0.0;
  const CvState before = s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Matrix2d R = 0.01 * Eigen::Matrix2d::Identity();
  EXPECT_EQ(cv_update(s, Eigen::Vector2d(nan, 0.0), R), KalmanStatus::kInvalidInput);
  EXPECT_EQ(cv_update(s, Eigen::Vector2d(0.0, 0.0), Eigen::Matrix2d::Constant(nan)),
            KalmanStatus::kInvalidInput);
  CvState singular = s;
  singular.P.setZero();
  EXPECT_EQ(cv_update(singular, Eigen::Vector2d(0.0, 0.0), Eigen::Matrix2d::Zero()),
            KalmanStatus::kInvalidInput);
  EXPECT_EQ(s.x, before.x);

  CvState huge;
  huge.x << -1e308, 0.0, 0.0, 0.0;
  EXPECT_EQ(cv_update(huge, Eigen::Vector2d(1e308, 0.0), R), KalmanStatus::kNotFinite);
  EXPECT_EQ(huge.x(0), -1e308);
  CvState fast;
  fast.x << 0.0, 0.0, 1e308, 0.0;
  EXPECT_EQ(cv_predict(fast, 1e10, 1.0), KalmanStatus::kNotFinite);
  EXPECT_EQ(fast.x(0), 0.0);
}

// Over 10,000 random steps (predictions with random dt, random robot motions, updates with
// random measurement noise from tiny to huge), the covariance stays symmetric positive definite.
TEST(KalmanCv, CovarianceStaysSymmetricPositiveDefiniteOver10kRandomSteps) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  CvState s = cv_init(Eigen::Vector2d(1.0, 2.0), 0.01 * Eigen::Matrix2d::Identity(), 1.5);
  int updates = 0;
  for (int k = 0; k < 10000; ++k) {
    const double dt = std::pow(10.0, -3.0 + 3.0 * u(rng));  // 1 ms .. 1 s
    ASSERT_EQ(cv_predict(s, dt, std::pow(10.0, -2.0 + 3.0 * u(rng))), KalmanStatus::kOk);
    if (u(rng) < 0.5) {
      cv_ego_motion(s, Pose2D{0.2 * n(rng), 0.2 * n(rng), 0.5 * n(rng)});
    }
    if (u(rng) < 0.8) {
      // Random SPD noise with condition numbers up to 1e6 and scales 1e-6 .. 1 m^2.
      const double scale = std::pow(10.0, -6.0 + 6.0 * u(rng));
      const double a = std::atan2(n(rng), n(rng));
      Eigen::Matrix2d Q;
      Q << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
      const Eigen::Vector2d ev(scale, scale * std::pow(10.0, -6.0 * u(rng)));
      const Eigen::Matrix2d R = Q * ev.asDiagonal() * Q.transpose();
      const Eigen::Vector2d z = s.x.head<2>() + Eigen::Vector2d(n(rng), n(rng));
      ASSERT_EQ(cv_update(s, z, R), KalmanStatus::kOk) << "step " << k;
      ++updates;
    }
    ASSERT_TRUE(is_symmetric_positive_definite(s.P)) << "step " << k << "\n" << s.P;
    // Re-anchor now and then so the random walk stays in a sane range.
    if (k % 1000 == 999) s.x.head<2>().setZero();
  }
  EXPECT_GT(updates, 7000);
}

// The SPD check itself rejects asymmetric and indefinite matrices (so the test above can fail).
TEST(KalmanCv, PositiveDefiniteCheckRejectsBadMatrices) {
  CvMatrix P = CvMatrix::Identity();
  EXPECT_TRUE(is_symmetric_positive_definite(P));
  P(0, 1) = 0.1;
  EXPECT_FALSE(is_symmetric_positive_definite(P));
  P = CvMatrix::Identity();
  P(2, 2) = -1e-9;
  EXPECT_FALSE(is_symmetric_positive_definite(P));
}

// The closed-form largest eigenvalue of a symmetric 2x2 matrix equals Eigen's.
TEST(KalmanCv, LargestEigenvalueMatchesEigen) {
  Eigen::Matrix2d m;
  m << 2.0, 0.7, 0.7, 0.5;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(m);
  EXPECT_NEAR(largest_eigenvalue(m), es.eigenvalues().maxCoeff(), 1e-12);
}

// The measurement noise adds the cell quantisation and a share of the shape's spread.
TEST(KalmanCv, MeasurementCovarianceAsDocumented) {
  KalmanCvParams p;
  p.measurement_sigma_m = 0.1;
  p.spread_gain = 0.5;
  Eigen::Matrix2d spread;
  spread << 0.2, 0.04, 0.04, 0.1;
  const Eigen::Matrix2d R = cv_measurement_covariance(p, spread, 0.1);
  const double base = 0.01 + 0.01 / 12.0;
  EXPECT_NEAR(R(0, 0), base + 0.1, 1e-12);
  EXPECT_NEAR(R(1, 1), base + 0.05, 1e-12);
  EXPECT_NEAR(R(0, 1), 0.02, 1e-12);
}

// The standing prediction (a coasting track that is not moving): the state is held, the
// velocity is not integrated into the position, the covariance grows by Q only.
TEST(KalmanCv, StandingPredictionHoldsThePositionAndAddsOnlyTheProcessNoise) {
  CvState s;
  s.x << 1.0, 2.0, 0.8, -0.4;
  s.P = CvMatrix::Identity();
  s.P(0, 2) = s.P(2, 0) = 0.1;
  const CvState before = s;
  ASSERT_EQ(cv_predict_standing(s, 0.05, 0.5), KalmanStatus::kOk);
  EXPECT_EQ(s.x, before.x);
  EXPECT_TRUE(s.P.isApprox(before.P + cv_process_noise(0.05, 0.5), 1e-12));
  CvState cv = before;
  ASSERT_EQ(cv_predict(cv, 0.05, 0.5), KalmanStatus::kOk);
  EXPECT_GT(cv.P(0, 0), s.P(0, 0) + 0.05 * 0.05 * 0.9) << "CV integrates P_vv dt^2";
  for (const double dt : {0.0, -0.05, std::numeric_limits<double>::quiet_NaN()}) {
    CvState t = before;
    EXPECT_EQ(cv_predict_standing(t, dt, 0.5), KalmanStatus::kInvalidDt) << dt;
    EXPECT_EQ(t.x, before.x);
  }
}

}  // namespace
}  // namespace safetrack
