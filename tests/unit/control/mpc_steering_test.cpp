// MpcSteering: the model against integration, the QP against known optima and an exhaustive
// search, the controller's plan against hand and least-squares solutions, its limits, its
// allocations, and the closed loop on the simulated truck next to the seed's steering law.
#include "control/mpc_steering.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/steering.hpp"
#include "core/alloc_counter.hpp"
#include "geometry/pose2.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::control {
namespace {

using geometry::kDegToRad;

// ------------------------------------------------------------------------------------------
// The model.

// The continuous model of mpc_steering.hpp, integrated with RK4 in fine steps.
Eigen::Vector3d integrate(Eigen::Vector3d xi, double u, double v, double l, double d, double tau,
                          double duration_s) {
  const auto rate = [&](const Eigen::Vector3d& s) {
    return Eigen::Vector3d(v * s(1) + d * v / l * s(2), v / l * s(2), (u - s(2)) / tau);
  };
  constexpr int kSteps = 2000;
  const double h = duration_s / kSteps;
  for (int i = 0; i < kSteps; ++i) {
    const Eigen::Vector3d k1 = rate(xi);
    const Eigen::Vector3d k2 = rate(xi + 0.5 * h * k1);
    const Eigen::Vector3d k3 = rate(xi + 0.5 * h * k2);
    const Eigen::Vector3d k4 = rate(xi + h * k3);
    xi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return xi;
}

TEST(MpcModel, DiscretisationIsExactForAHeldCommand) {
  const double v = 0.4, l = 1.6, d = 1.65, tau = 0.15, t = 0.05;
  const mpc::ErrorModel m = mpc::discretise(v, l, d, tau, t);
  const Eigen::Vector3d xi(0.2, -0.1, 0.05);
  const double u = -0.3;
  const Eigen::Vector3d exact = integrate(xi, u, v, l, d, tau, t);
  const Eigen::Vector3d stepped = m.a * xi + m.b * u;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(stepped(i), exact(i), 1e-12) << i;
}

TEST(MpcModel, WithoutLagTheWheelFollowsAtOnce) {
  const double v = 0.5, l = 1.6, d = 1.65, t = 0.05;
  const mpc::ErrorModel m = mpc::discretise(v, l, d, 0.0, t);
  // delta = u over the whole step: e_theta gains v T u / L, e_y gains v T e_theta plus
  // v^2 T^2 u / (2 L) (the heading turning) plus d v T u / L (the lead point swinging).
  EXPECT_DOUBLE_EQ(m.a(0, 1), v * t);
  EXPECT_DOUBLE_EQ(m.a(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(m.a(2, 2), 0.0);
  EXPECT_NEAR(m.b(0), v * v * t * t / (2 * l) + d * v * t / l, 1e-15);
  EXPECT_NEAR(m.b(1), v * t / l, 1e-15);
  EXPECT_DOUBLE_EQ(m.b(2), 1.0);
}

// ------------------------------------------------------------------------------------------
// The QP.

TEST(IncrementQp, FeasibleUnconstrainedMinimumIsOneSolve) {
  Eigen::Matrix3d h;
  h << 4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0;
  const Eigen::Vector3d f(0.1, -0.2, 0.05);
  mpc::IncrementQp<3> qp;
  ASSERT_TRUE(qp.set_hessian(h));
  const auto r = qp.solve(f, 0.0, 1.0, 1.0, 50);
  const Eigen::Vector3d expected = -h.inverse() * f;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.x(i), expected(i), 1e-14);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.active, 0);
  EXPECT_TRUE(r.converged);
}

TEST(IncrementQp, KnownOptimaWithActiveBounds) {
  mpc::IncrementQp<3> qp;
  ASSERT_TRUE(qp.set_hessian(Eigen::Matrix3d::Identity()));
  // H = I: the QP is the projection of -f onto the feasible set.
  {
    // Aiming at (10, 10, 10) with steps of at most 1 and an angle of at most 2.5 from 0: only the
    // final angle binds, and the three steps share it equally.
    const auto r = qp.solve(-Eigen::Vector3d(10, 10, 10), 0.0, 2.5, 1.0, 50);
    ASSERT_TRUE(r.converged);
    EXPECT_NEAR(r.x(0), 2.5 / 3, 1e-14);
    EXPECT_NEAR(r.x(1), 2.5 / 3, 1e-14);
    EXPECT_NEAR(r.x(2), 2.5 / 3, 1e-14);
    EXPECT_NEAR(r.x.sum(), 2.5, 1e-14);  // the bound, exactly
    EXPECT_EQ(r.active, 1);
  }
  {
    // Only the step limits bind: the projection onto the box.
    const auto r = qp.solve(-Eigen::Vector3d(3, -3, 0.5), 0.0, 10.0, 1.0, 50);
    ASSERT_TRUE(r.converged);
    EXPECT_DOUBLE_EQ(r.x(0), 1.0);
    EXPECT_DOUBLE_EQ(r.x(1), -1.0);
    EXPECT_NEAR(r.x(2), 0.5, 1e-15);
    EXPECT_EQ(r.active, 2);
  }
  {
    // Starting 0.1 below the bound, aiming at (1, 1, -2) with steps of at most 0.5: the second
    // angle binds (x0 + x1 <= 0.1, shared equally; the first angle, 0.95, does not), and the third
    // step stops at its rate limit.
    const auto r = qp.solve(-Eigen::Vector3d(1, 1, -2), 0.9, 1.0, 0.5, 50);
    ASSERT_TRUE(r.converged);
    EXPECT_NEAR(r.x(0), 0.05, 1e-15);
    EXPECT_NEAR(r.x(1), 0.05, 1e-15);
    EXPECT_DOUBLE_EQ(r.x(2), -0.5);
    EXPECT_EQ(r.active, 2);
  }
}

// The optimum by brute force: every choice of active constraints (each of the 2N rows off, at
// its upper or at its lower bound), the equality-constrained minimum of each, the best feasible.
Eigen::VectorXd exhaustive(const Eigen::MatrixXd& h, const Eigen::VectorXd& f, double u_prev,
                           double bound, double rate) {
  const int n = static_cast<int>(f.size());
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(2 * n, n);
  for (int i = 0; i < n; ++i) {
    rows(i, i) = 1.0;
    for (int j = 0; j <= i; ++j) rows(n + i, j) = 1.0;
  }
  const auto upper = [&](int r, int side) { return r < n ? rate : bound - side * u_prev; };
  Eigen::VectorXd best;
  double best_cost = std::numeric_limits<double>::infinity();
  int combinations = 1;
  for (int i = 0; i < 2 * n; ++i) combinations *= 3;
  for (int code = 0; code < combinations; ++code) {
    std::vector<int> active_rows, sides;
    for (int r = 0, c = code; r < 2 * n; ++r, c /= 3) {
      if (c % 3 == 0) continue;
      active_rows.push_back(r);
      sides.push_back(c % 3 == 1 ? 1 : -1);
    }
    const int m = static_cast<int>(active_rows.size());
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n + m, n + m);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + m);
    kkt.topLeftCorner(n, n) = h;
    rhs.head(n) = -f;
    for (int k = 0; k < m; ++k) {
      const Eigen::RowVectorXd a = sides[k] * rows.row(active_rows[k]);
      kkt.block(n + k, 0, 1, n) = a;
      kkt.block(0, n + k, n, 1) = a.transpose();
      rhs(n + k) = upper(active_rows[k], sides[k]);
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(kkt);
    if (lu.rank() < n + m) continue;  // dependent constraints: another combination covers it
    const Eigen::VectorXd x = lu.solve(rhs).head(n);
    bool feasible = true;
    for (int r = 0; r < 2 * n; ++r) {
      const double value = rows.row(r).dot(x);
      feasible = feasible && value <= upper(r, 1) + 1e-10 && -value <= upper(r, -1) + 1e-10;
    }
    const double cost = 0.5 * x.dot(h * x) + f.dot(x);
    if (feasible && cost < best_cost) {
      best_cost = cost;
      best = x;
    }
  }
  return best;
}

TEST(IncrementQp, MatchesExhaustiveSearchOnRandomProblems) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  mpc::IncrementQp<3> qp;
  int constrained = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::Matrix3d m;
    for (int i = 0; i < 9; ++i) m(i) = uniform(rng);
    const Eigen::Matrix3d h = m.transpose() * m + 0.05 * Eigen::Matrix3d::Identity();
    Eigen::Vector3d f;
    for (int i = 0; i < 3; ++i) f(i) = 2.0 * uniform(rng);
    const double bound = 1.0, rate = 0.4, u_prev = 0.95 * uniform(rng);
    ASSERT_TRUE(qp.set_hessian(h));
    const auto r = qp.solve(f, u_prev, bound, rate, 60);
    ASSERT_TRUE(r.converged) << trial;
    const Eigen::VectorXd expected = exhaustive(h, f, u_prev, bound, rate);
    ASSERT_EQ(expected.size(), 3);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.x(i), expected(i), 1e-9) << trial << " " << i;
    // A warm start (any plan, here a random one) changes the path, not the answer.
    const Eigen::Vector3d warm(uniform(rng), uniform(rng), uniform(rng));
    const auto w = qp.solve(f, u_prev, bound, rate, 60, &warm);
    ASSERT_TRUE(w.converged) << trial;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(w.x(i), expected(i), 1e-9) << trial << " " << i;
    // Within the limits to rounding, whether a limit is active or not.
    double u = u_prev;
    for (int i = 0; i < 3; ++i) {
      u += r.x(i);
      EXPECT_LE(std::abs(r.x(i)), rate + 1e-14);
      EXPECT_LE(std::abs(u), bound + 1e-14);
    }
    if (r.active > 0) ++constrained;
  }
  EXPECT_GT(constrained, 40);  // the test exercised the active set, not only the free case
}

// ------------------------------------------------------------------------------------------
// The controller's plan.

MpcConfig tiny_config() {
  MpcConfig c;
  c.heading_weight_per_rad2 = 50.0;  // every output weighted, so the hand formula covers all
  return c;
}

TEST(MpcSteering, OneStepPlanByHand) {
  // Np = Nc = 1 without a lag: one increment, one predicted step, J a parabola in it.
  MpcConfig config = tiny_config();
  config.actuator_time_constant_s = 0.0;
  const SteeringGeometry g;
  BasicMpcSteering<1, 1> mpc(g, config);
  const double v = 0.4, t = config.sample_time_s, l = g.wheelbase_m, d = g.lead_m;
  const double ey = 0.0015, eth = -0.001, delta = 0.003, u_prev = 0.004;
  mpc.reset(u_prev);
  const double command = mpc.steer({ey, eth, 0.0}, v, delta, t);

  // After one step with u = u_prev + x: e_y1 = ey + v T eth + b0 u, e_theta1 = eth + b1 u, and
  // the outputs [e_y1, e_y1 - d e_theta1, e_theta1, u] are alpha + beta x.
  const double b0 = v * v * t * t / (2 * l) + d * v * t / l, b1 = v * t / l;
  const double ey1 = ey + v * t * eth + b0 * u_prev, eth1 = eth + b1 * u_prev;
  const double alpha[4] = {ey1, ey1 - d * eth1, eth1, u_prev};
  const double beta[4] = {b0, b0 - d * b1, b1, 1.0};
  const double w[4] = {config.lateral_weight_per_m2, config.axle_lateral_weight_per_m2,
                       config.heading_weight_per_rad2, config.steer_weight_per_rad2};
  double num = 0.0, den = config.increment_weight_per_rad2;
  for (int i = 0; i < 4; ++i) {
    num += w[i] * alpha[i] * beta[i];
    den += w[i] * beta[i] * beta[i];
  }
  const double x = -num / den;
  ASSERT_LT(std::abs(x), g.max_steer_rate_radps * t);  // the test means the free case
  EXPECT_NEAR(mpc.planned_increments()(0), x, 1e-14);
  EXPECT_EQ(mpc.last_solve().iterations, 0);
  // dt = T: the whole first increment is applied.
  EXPECT_NEAR(command, u_prev + x, 1e-14);
}

TEST(MpcSteering, UnconstrainedPlanIsTheLeastSquaresSolution) {
  constexpr int kNp = 3, kNc = 2;
  const MpcConfig config = tiny_config();
  const SteeringGeometry g;
  BasicMpcSteering<kNp, kNc> mpc(g, config);
  const double v = 0.35;
  const double ey = 0.001, eth = 0.0005, delta = 0.0002, u_prev = 0.0001;
  mpc.reset(u_prev);
  (void)mpc.steer({ey, eth, 0.0}, v, delta, 0.01);
  ASSERT_EQ(mpc.last_solve().iterations, 0);

  // The prediction by stepping the augmented model, independently of the controller's stacking:
  // Psi from the state alone, Theta's columns from one unit increment each.
  const mpc::ErrorModel m = mpc::discretise(v, g.wheelbase_m, g.lead_m,
                                            config.actuator_time_constant_s, config.sample_time_s);
  const auto outputs = [&](Eigen::Vector4d chi, const Eigen::Vector2d& increments) {
    Eigen::Matrix<double, 4 * kNp, 1> z;
    for (int j = 0; j < kNp; ++j) {
      const double u = chi(3) + (j < kNc ? increments(j) : 0.0);
      Eigen::Vector3d xi = chi.head<3>();
      xi = m.a * xi + m.b * u;
      chi << xi, u;
      z.segment<4>(4 * j) << chi(0), chi(0) - g.lead_m * chi(1), chi(1), chi(3);
    }
    return z;
  };
  const Eigen::Vector4d chi(ey, eth, delta, u_prev);
  const Eigen::Matrix<double, 4 * kNp, 1> psi_chi = outputs(chi, Eigen::Vector2d::Zero());
  Eigen::Matrix<double, 4 * kNp, kNc> theta;
  for (int i = 0; i < kNc; ++i) {
    theta.col(i) = outputs(Eigen::Vector4d::Zero(), Eigen::Vector2d::Unit(i));
  }
  // min ||W^1/2 (Psi chi + Theta x)||^2 + r ||x||^2 as one stacked least-squares problem, by QR.
  const Eigen::Vector4d w(config.lateral_weight_per_m2, config.axle_lateral_weight_per_m2,
                          config.heading_weight_per_rad2, config.steer_weight_per_rad2);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4 * kNp + kNc, kNc);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(4 * kNp + kNc);
  for (int row = 0; row < 4 * kNp; ++row) {
    a.row(row) = std::sqrt(w(row % 4)) * theta.row(row);
    b(row) = -std::sqrt(w(row % 4)) * psi_chi(row);
  }
  a.bottomRows(kNc) =
      std::sqrt(config.increment_weight_per_rad2) * Eigen::MatrixXd::Identity(kNc, kNc);
  const Eigen::VectorXd expected = a.colPivHouseholderQr().solve(b);
  for (int i = 0; i < kNc; ++i) {
    EXPECT_NEAR(mpc.planned_increments()(i), expected(i), 1e-12 * (1.0 + std::abs(expected(i))))
        << i;
  }
}

TEST(MpcSteering, LimitsHoldExactlyWhenActive) {
  const SteeringGeometry g;
  MpcSteering mpc(g, MpcConfig{});
  mpc.reset(0.0);
  const double dt = 0.01, v = 0.4;
  const double rate_step = g.max_steer_rate_radps * mpc.config().sample_time_s;
  // Far to the right of the line: the plan turns left as fast as allowed, up to the bound.
  double previous = 0.0;
  bool saw_rate_limit = false, saw_planned_rate = false, saw_planned_bound = false;
  for (int i = 0; i < 300; ++i) {
    const double u = mpc.steer({-3.0, 0.0, 0.0}, v, previous, dt);
    EXPECT_LE(std::abs(u - previous), g.max_steer_rate_radps * dt + 1e-15) << i;
    EXPECT_LE(std::abs(u), g.max_steer_rad) << i;
    saw_rate_limit =
        saw_rate_limit || std::abs(std::abs(u - previous) - g.max_steer_rate_radps * dt) < 1e-15;
    // The whole plan is within the limits, and on them where they are active.
    double planned = previous;
    for (int k = 0; k < MpcSteering::kControlSteps; ++k) {
      const double step = mpc.planned_increments()(k);
      planned += step;
      EXPECT_LE(std::abs(step), rate_step + 1e-15);
      EXPECT_LE(std::abs(planned), g.max_steer_rad + 1e-15);
      saw_planned_rate = saw_planned_rate || std::abs(step) == rate_step;
    }
    saw_planned_bound = saw_planned_bound || std::abs(planned - g.max_steer_rad) <= 1e-15;
    EXPECT_GT(mpc.last_solve().active, 0);
    EXPECT_TRUE(mpc.last_solve().converged);
    previous = u;
  }
  EXPECT_TRUE(saw_rate_limit);
  EXPECT_TRUE(saw_planned_rate);
  EXPECT_TRUE(saw_planned_bound);
  // The command closes in on the bound (by the share of the planned last step) but never passes.
  EXPECT_NEAR(previous, g.max_steer_rad, 1e-9);
  // The first call from straight ahead: exactly one period's worth of the rate limit.
  mpc.reset(0.0);
  EXPECT_NEAR(mpc.steer({-3.0, 0.0, 0.0}, v, 0.0, dt), g.max_steer_rate_radps * dt, 1e-16);
  // To the left of the line, symmetric.
  mpc.reset(0.0);
  EXPECT_NEAR(mpc.steer({3.0, 0.0, 0.0}, v, 0.0, dt), -g.max_steer_rate_radps * dt, 1e-16);
}

TEST(MpcSteering, NoAllocationInSteer) {
  MpcSteering mpc(SteeringGeometry{}, MpcConfig{});
  mpc.reset(0.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  // Constructed and first used outside the counting scope, like the loop's start-up.
  double u = mpc.steer({0.1, 0.0, 0.0}, 0.4, 0.0, 0.01);
  const int rebuilds_before = mpc.last_solve().rebuilds;
  const std::uint64_t before = core::alloc_counter::thread_count();
  {
    const core::alloc_counter::ScopedCounting counting;
    for (int i = 0; i < 1000; ++i) {
      // Errors from tiny (unconstrained) to large (rate and angle limits), speeds from creeping
      // to 1.2 m/s so H and F are rebuilt on the way.
      const double scale = i % 3 == 0 ? 0.005 : 1.0;
      const double speed = 0.65 + 0.55 * std::sin(0.01 * i);
      u = mpc.steer({scale * uniform(rng), 0.3 * scale * uniform(rng), 0.0}, speed, u, 0.01);
    }
  }
  EXPECT_EQ(core::alloc_counter::thread_count() - before, 0u);
  EXPECT_GT(mpc.last_solve().rebuilds, rebuilds_before + 10);
}

TEST(MpcSteering, InterfaceAndBadInputs) {
  const SteeringGeometry g;
  MpcSteering mpc(g, MpcConfig{});
  EXPECT_STREQ(mpc.name(), "mpc");
  mpc.reset(0.2);
  // Nothing to act on: the wheel stays where it was commanded.
  EXPECT_EQ(mpc.steer({std::nan(""), 0.0, 0.0}, 0.4, 0.2, 0.01), 0.2);
  EXPECT_EQ(mpc.steer({0.1, 0.0, 0.0}, 0.4, 0.2, 0.0), 0.2);
  // Standstill and reversing use the slowest forward model.
  (void)mpc.steer({0.1, 0.0, 0.0}, -0.5, 0.2, 0.01);
  EXPECT_DOUBLE_EQ(mpc.last_solve().model_speed_mps, MpcConfig{}.min_model_speed_mps);
  // A wheel reset beyond the limit: the first command comes back within it.
  mpc.reset(1.3);
  EXPECT_LE(std::abs(mpc.steer({0.0, 0.0, 0.0}, 0.4, 1.3, 0.01)), g.max_steer_rad);

  MpcConfig bad;
  bad.increment_weight_per_rad2 = 0.0;
  EXPECT_THROW({ const MpcSteering m(g, bad); }, std::invalid_argument);
  bad = MpcConfig{};
  bad.sample_time_s = -0.05;
  EXPECT_THROW({ const MpcSteering m(g, bad); }, std::invalid_argument);
  SteeringGeometry bad_geometry;
  bad_geometry.wheelbase_m = 0.0;
  EXPECT_THROW({ const MpcSteering m(bad_geometry, MpcConfig{}); }, std::invalid_argument);
}

// ------------------------------------------------------------------------------------------
// The closed loop on the simulated truck.

struct Start {
  double lateral_m;
  double heading_deg;
  double speed_mps;
};

struct Outcome {
  double converged_after_m;  // axle travel after which the tips stayed within the band
  double final_lateral_m;
  double final_heading_rad;
  double max_abs_command_rad;
  int max_qp_iterations;  // MpcSteering only
  bool qp_converged;      // every QP, MpcSteering only
};

constexpr double kBandLateralM = 0.005;
constexpr double kBandHeadingRad = 0.3 * kDegToRad;
constexpr double kHeelOffsetM = 0.45;

// Drives `run_m` along the line y = 0 (direction +x) from the start, the truck stepped at 200 Hz
// and the controller at 100 Hz, with the actuator of reference/closed-loop.md.
// With `noise`, the controller sees the error with Gaussian noise of that many metres and
// radians (sigma; Box-Muller on the engine, so the run is the same on every standard library).
struct Noise {
  double lateral_m = 0.0;
  double heading_rad = 0.0;
};

Outcome drive(SteeringController& controller, const SteeringGeometry& g, const Start& s,
              double run_m, const Noise& noise = {}) {
  std::mt19937_64 rng(11);
  const auto normal = [&rng] {
    constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
    const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * kScale;
    const double u2 = static_cast<double>(rng() >> 11) * kScale;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  };
  sim::ForkliftModelParams params;
  params.steering_time_constant_s = 0.15;
  params.steering_dead_band_rad = 0.3 * kDegToRad;
  sim::ForkliftModel truck(params, 1);
  // Place the axle so that the tips (lead ahead of it) start at the given error.
  const double yaw = s.heading_deg * kDegToRad;
  const geometry::Pose2 axle{-g.lead_m * std::cos(yaw), s.lateral_m - g.lead_m * std::sin(yaw),
                             yaw};
  const geometry::Pose2 heel = geometry::ahead(axle, kHeelOffsetM);
  truck.set_pose(heel.x_m, heel.y_m, heel.yaw_rad);
  controller.reset(truck.state().steering_angle_rad);
  const ReferenceLine line{{0.0, 0.0, 0.0}};

  Outcome out{0.0, 0.0, 0.0, 0.0, 0, true};
  const auto* mpc = dynamic_cast<const MpcSteering*>(&controller);
  double command = 0.0;
  for (long tick = 0; truck.state().odometer_m < run_m; ++tick) {
    if (tick % 2 == 0) {
      const sim::ForkliftState& st = truck.state();
      const geometry::Pose2 axle_now = geometry::ahead({st.x_m, st.y_m, st.yaw_rad}, -kHeelOffsetM);
      const LineTracking e = track_error(axle_now, g.lead_m, line);
      LineTracking seen = e;
      seen.lateral_m += noise.lateral_m * normal();
      seen.heading_rad += noise.heading_rad * normal();
      command = controller.steer(seen, st.speed_mps, st.steering_angle_rad, 0.01);
      out.max_abs_command_rad = std::max(out.max_abs_command_rad, std::abs(command));
      if (mpc != nullptr) {
        out.max_qp_iterations = std::max(out.max_qp_iterations, mpc->last_solve().iterations);
        out.qp_converged = out.qp_converged && mpc->last_solve().converged;
      }
      const bool in_band =
          std::abs(e.lateral_m) < kBandLateralM && std::abs(e.heading_rad) < kBandHeadingRad;
      if (!in_band) out.converged_after_m = st.odometer_m;
      out.final_lateral_m = e.lateral_m;
      out.final_heading_rad = e.heading_rad;
    }
    sim::ActuatorInputs in;
    in.enabled = true;
    in.speed_mps = s.speed_mps;
    in.steering_angle_rad = command;
    truck.step(0.005, in);
  }
  return out;
}

TEST(MpcSteering, ClosedLoopConvergesOnTheSimulatedTruck) {
  const SteeringGeometry g;  // the tine tips, 1.65 m ahead of the drive axle
  constexpr double kRunM = 20.0;
  const Start starts[] = {
      {0.3, 10.0, 0.4}, {0.3, 10.0, 0.3},  {0.3, 10.0, 0.5}, {-0.3, -10.0, 0.4},
      {-0.5, 0.0, 0.4}, {0.5, -15.0, 0.3}, {0.0, 10.0, 0.5}, {0.4, 5.0, 0.5},
  };
  for (const Start& s : starts) {
    MpcSteering mpc(g, MpcConfig{});
    SteeringLaw law(g, SteeringLawGains{});
    const Outcome a = drive(mpc, g, s, kRunM);
    const Outcome b = drive(law, g, s, kRunM);
    const auto distance = [&](const Outcome& o) {
      char text[32];
      if (o.converged_after_m < kRunM - 1.0) {
        std::snprintf(text, sizeof text, "%.2f m", o.converged_after_m);
      } else {
        std::snprintf(text, sizeof text, "not within %.0f m", kRunM);
      }
      return std::string(text);
    };
    std::printf(
        "start e_y %+.2f m, e_theta %+5.1f deg, %.1f m/s: within 5 mm / 0.3 deg after mpc %s, "
        "steering law %s (final e_y mpc %+.1f mm, law %+.1f mm; mpc QP iterations <= %d)\n",
        s.lateral_m, s.heading_deg, s.speed_mps, distance(a).c_str(), distance(b).c_str(),
        a.final_lateral_m * 1e3, b.final_lateral_m * 1e3, a.max_qp_iterations);
    // Within a few metres, and it stays there for the rest of the run.
    EXPECT_LT(a.converged_after_m, 5.0) << s.lateral_m << " " << s.heading_deg;
    EXPECT_LT(std::abs(a.final_lateral_m), kBandLateralM);
    EXPECT_LT(std::abs(a.final_heading_rad), kBandHeadingRad);
    EXPECT_LE(a.max_abs_command_rad, g.max_steer_rad);
    EXPECT_TRUE(a.qp_converged);
  }
}

TEST(MpcSteering, ClosedLoopConvergesWithMeasurementNoise) {
  // A pallet estimate that wanders by 2 mm and 0.1 deg (sigma) call to call: the increment
  // weight keeps the steering from chasing it, and the tips still settle within the band.
  const SteeringGeometry g;
  MpcSteering mpc(g, MpcConfig{});
  const Outcome a = drive(mpc, g, {0.3, 10.0, 0.4}, 12.0, {0.002, 0.1 * kDegToRad});
  std::printf("with noise 2 mm / 0.1 deg: within 5 mm / 0.3 deg after %.2f m\n",
              a.converged_after_m);
  EXPECT_LT(a.converged_after_m, 5.0);
  EXPECT_TRUE(a.qp_converged);
}

}  // namespace
}  // namespace forklift::control
