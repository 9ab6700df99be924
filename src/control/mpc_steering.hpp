#pragma once
// A predictive steering controller in incremental (delta-u) form (seed 003,
// reference/closed-loop.md): the error of the controlled point about the reference line and the
// steering actuator as a linear model at the current speed, predicted over Np steps, with the
// steering increments of the next Nc steps as decision variables and the steering angle and rate
// limits as hard constraints.
//
// Model, one MPC step of T = MpcConfig::sample_time_s (exact zero-order-hold discretisation,
// mpc::discretise): continuous and linearised about the line (steering.hpp: e_y' = v sin(e_theta)
// + d cos(e_theta) yaw', yaw' = v tan(delta) / L), with the wheel delta following the command u
// through a first-order lag of time constant tau,
//     e_y' = v e_theta + (d v / L) delta,   e_theta' = (v / L) delta,   delta' = (u - delta) / tau,
// xi = [e_y, e_theta, delta], xi(k+1) = A xi + B u; delta starts from the measured wheel angle.
// Augmented with the last command, chi = [xi; u(k-1)], and driven by Delta u(k) = u(k) - u(k-1):
//     chi(k+1) = [A B; 0 1] chi(k) + [B; 1] Delta u(k).
// Outputs z = [e_y, e_y - d e_theta, e_theta, u(k-1)]: the lateral error of the controlled point,
// that of the drive axle, the heading error and the command. Stacking z(k+1..k+Np), with the
// increments after Nc zero (the wheel then holds its angle): Z = Psi chi + Theta DeltaU, and
//     J = ||Z||^2_Q + r ||DeltaU||^2 = DeltaU' H DeltaU + 2 (F chi)' DeltaU + const,
//     H = Theta' Q Theta + r I,  F = Theta' Q Psi.
// H and F depend only on the speed: they (and H's factor) are rebuilt, allocation-free, when the
// speed has moved more than MpcConfig::model_speed_tolerance from the one they were built for.
//
// Why the axle's lateral error and not a heading weight: with q_y on the controlled point alone,
// the cheap-control optimum holds e_y at 0 and lets e_theta die out along the zero of the
// controlled point's dynamics, over a length constant d (1.65 m for the tine tips); a heading
// weight lengthens it to sqrt(d^2 + q_theta / q_y), while weighting a second point at the axle
// shortens it to d / sqrt(1 + q_a / q_y) (the roots of the LQR's return-difference equation per
// metre travelled). Both points on the line is also what an insertion needs.
//
// Constraints: |Delta u(k+i)| <= max_steer_rate_radps T and |u(k-1) + sum_{j<=i} Delta u(k+j)|
// <= max_steer_rad, i < Nc (the angle bound then holds for the rest of the horizon too). The
// second set is a polytope in DeltaU, not a box: mpc::IncrementQp solves the QP exactly with a
// primal active-set method; when the unconstrained minimum is feasible that is one LLT solve.
//
// Rates: the caller runs at its own period dt (100 Hz in the daemon); the model's step T is
// longer (0.05 s), so Np steps see far enough ahead (4 s: 1.6 m at 0.4 m/s) with a tiny QP. The QP
// is solved on every call, from the newest error, and the command moves by the first planned
// increment times the call's share of the step, Delta u(k) min(dt / T, 1): the increment was
// planned for a whole step, and applying all of it on every call would turn the wheel T / dt
// times faster than the plan's weight and rate limit intend (in closed-loop simulation, solving
// only once per step and ramping towards the plan in between was less robust to aggressive
// weights). Either way the command respects |u| <= max_steer_rad and |du| <= max_steer_rate_radps
// dt per call.
//
// Like SteeringLaw it is a law for driving forward: the model is built at max(speed,
// min_model_speed_mps), so standstill and reversing are steered as slow forward driving (a point
// ahead of the axle cannot be held on a line backwards, steering.hpp).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "control/steering.hpp"

namespace forklift::control {

// Horizons of MpcSteering, compile-time so every matrix is fixed-size: 80 steps of 0.05 s (4 s,
// 1.6 m at 0.4 m/s) of prediction, increments over the first 10 (0.5 s); the steering angle is
// held after that, so a plan must end with the truck settling, not merely turned towards the line.
// In closed-loop simulation the worst start converged after 5.5 m with 40 steps, 3.4 m with 80 and
// 4.1 m with 120; 10 increments keep the QP
// at 10 variables and 40 constraints.
inline constexpr int kMpcPredictionSteps = 80;
inline constexpr int kMpcControlSteps = 10;

struct MpcConfig {
  double sample_time_s = 0.05;             // the model's step T
  double actuator_time_constant_s = 0.15;  // tau of the steering lag (0: the wheel follows at once)
  // Weights of the cost, per predicted step; only their ratios matter. 1 cm at the controlled
  // point costs 1, 1 cm at the axle 30, a 0.01 rad increment 10. Tuned in closed-loop simulation
  // (lag 0.15 s, dead band 0.3 deg, 0.3-0.5 m/s): r hardly changes the convergence from 20 up to
  // 1e5 without noise, but with 2 mm / 0.1 deg of measurement noise r = 20 kept the steering on
  // its rate limit nearly all the time and never settled, while r = 1e5 settles as fast as
  // without noise (about 0.1 rad/s of steering activity); much larger r lets the dead band hold
  // the tips off by a millimetre or two.
  double lateral_weight_per_m2 = 1.0e4;       // q_y on the controlled point's e_y
  double axle_lateral_weight_per_m2 = 3.0e5;  // q_a on the drive axle's e_y - d e_theta
  double heading_weight_per_rad2 = 0.0;       // q_theta on e_theta (see above: slows convergence)
  double steer_weight_per_rad2 = 1.0;         // q_u: a small pull of the command to straight
  double increment_weight_per_rad2 = 1.0e5;   // r on each Delta u (> 0: H positive definite)
  double min_model_speed_mps = 0.1;           // the model's speed at standstill or reversing
  double model_speed_tolerance = 0.03;        // relative speed change that rebuilds H and F
  int max_qp_iterations = 100;                // active-set iterations (each adds or drops one)
};

namespace mpc {

// One MPC step of the error and actuator model: xi(k+1) = a xi(k) + b u(k), xi = [e_y, e_theta,
// delta], exact for a command held over the step.
struct ErrorModel {
  Eigen::Matrix3d a;
  Eigen::Vector3d b;
};
ErrorModel discretise(double speed_mps, double wheelbase_m, double lead_m, double time_constant_s,
                      double sample_time_s);

// Throws std::invalid_argument naming the first value out of range.
void validate(const SteeringGeometry& geometry, const MpcConfig& config);

// The QP of the incremental MPC over N increments x (steering changes per step, rad):
//   minimise 1/2 x' H x + f' x
//   subject to |x_i| <= rate_limit and |u_prev + sum_{j<=i} x_j| <= bound, i < N.
// Primal active-set (Nocedal & Wright, 16.3), range-space on H's factor, from a feasible start
// (the best of a few candidate plans clipped to the limits, see solve()), so every iterate is
// feasible and an early stop still returns a plan within the limits. The working set's normals
// stay linearly independent (a constraint can only block a step it is not parallel to), so its
// Schur complement N_w' H^-1 N_w is positive definite; it is padded to N x N with the identity so
// all matrices are fixed-size and nothing allocates. At the end the plan is put exactly back onto
// its active constraints (rounding in the range-space step can move it off by 1e-16 of the
// unconstrained minimum, which is large when the error is).
template <int N>
class IncrementQp {
 public:
  using Vector = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;

  struct Result {
    Vector x = Vector::Zero();
    int iterations = 0;     // active-set iterations (0: the unconstrained minimum was feasible)
    int active = 0;         // constraints active at the solution
    bool converged = true;  // false: stopped at max_iterations on a feasible, suboptimal x
  };

  // H symmetric positive definite; returns false (and keeps the previous H) when it is not.
  bool set_hessian(const Matrix& h);

  // `u_prev` is clamped to the bound first, so the problem is always feasible.
  // `warm`, when given, is a plan to start from (the last one), clipped to the limits.
  [[nodiscard]] Result solve(const Vector& f, double u_prev, double bound, double rate_limit,
                             int max_iterations, const Vector* warm = nullptr) const;

 private:
  // Constraint rows 0..N-1: x_i; rows N..2N-1: sum_{j<=i-N} x_j. A working-set entry is a row and
  // a side (+1: the upper bound, -1: the lower).
  static constexpr int kRows = 2 * N;
  using Normals = Eigen::Matrix<double, N, kRows>;

  static double row_value(int row, const Vector& x, const Vector& prefix) {
    return row < N ? x(row) : prefix(row - N);
  }

  Matrix h_ = Matrix::Identity();
  Eigen::LLT<Matrix> llt_;
  Normals hinv_normals_ = Normals::Zero();     // H^-1 a_r per row
  Eigen::Matrix<double, kRows, kRows> gram_ =  // a_r' H^-1 a_s
      Eigen::Matrix<double, kRows, kRows>::Zero();
  bool ready_ = false;
};

}  // namespace mpc

template <int Np, int Nc>
class BasicMpcSteering final : public SteeringController {
  static_assert(Np >= 1 && Nc >= 1 && Nc <= Np, "1 <= Nc <= Np");

 public:
  static constexpr int kPredictionSteps = Np;
  static constexpr int kControlSteps = Nc;
  using Increments = Eigen::Matrix<double, Nc, 1>;
  using Augmented = Eigen::Matrix<double, 4, 1>;  // chi = [e_y, e_theta, delta, u(k-1)]

  struct SolveInfo {
    double model_speed_mps = 0.0;  // the speed H and F were built for
    int rebuilds = 0;              // H, F rebuilt since construction
    int iterations = 0;            // of the last QP
    int active = 0;                // constraints active in the last QP
    bool converged = true;
  };

  // Throws std::invalid_argument for a configuration out of range (mpc::validate).
  BasicMpcSteering(const SteeringGeometry& geometry, const MpcConfig& config);

  void reset(double steer_rad) override;
  double steer(const LineTracking& error, double speed_mps, double measured_steer_rad,
               double dt_s) override;
  [[nodiscard]] const char* name() const override { return "mpc"; }

  // The increments planned by the last call (DeltaU, rad per step), and how it was solved.
  [[nodiscard]] const Increments& planned_increments() const { return plan_; }
  [[nodiscard]] const SolveInfo& last_solve() const { return info_; }
  [[nodiscard]] const MpcConfig& config() const { return config_; }

 private:
  void rebuild(double speed_mps);

  SteeringGeometry geometry_;
  MpcConfig config_;
  mpc::IncrementQp<Nc> qp_;
  Eigen::Matrix<double, Nc, 4> f_ = Eigen::Matrix<double, Nc, 4>::Zero();  // F
  Increments plan_ = Increments::Zero();
  SolveInfo info_;
  bool built_ = false;
  double last_ = 0.0;  // u(k-1): the last command
};

// The controller the daemon uses.
using MpcSteering = BasicMpcSteering<kMpcPredictionSteps, kMpcControlSteps>;

// ---------------------------------------------------------------------------------------------
// Template definitions (header-only so tests can instantiate tiny horizons with known answers;
// MpcSteering itself is instantiated once, in mpc_steering.cpp).

namespace mpc {

template <int N>
bool IncrementQp<N>::set_hessian(const Matrix& h) {
  Eigen::LLT<Matrix> llt(h);
  if (llt.info() != Eigen::Success) return false;
  h_ = h;
  llt_ = llt;
  Normals normals = Normals::Zero();
  for (int i = 0; i < N; ++i) {
    normals(i, i) = 1.0;
    for (int j = 0; j <= i; ++j) normals(j, N + i) = 1.0;
  }
  hinv_normals_ = llt_.solve(normals);
  gram_ = normals.transpose() * hinv_normals_;
  ready_ = true;
  return true;
}

template <int N>
typename IncrementQp<N>::Result IncrementQp<N>::solve(const Vector& f, double u_prev, double bound,
                                                      double rate_limit, int max_iterations,
                                                      const Vector* warm) const {
  Result result;
  if (!ready_) return result;
  const double u0 = std::clamp(u_prev, -bound, bound);
  // Upper limit of side s of row r: s a_r' x <= limit.
  const auto limit = [&](int row, int side) { return row < N ? rate_limit : bound - side * u0; };
  const auto prefix_of = [](const Vector& v) {
    Vector p;
    double sum = 0.0;
    for (int i = 0; i < N; ++i) p(i) = sum += v(i);
    return p;
  };
  // Feasibility tolerance, relative to the limits: rounding in a prefix sum, not a violation.
  const double tol = 1e-12 * (1.0 + bound + rate_limit);

  const Vector unconstrained = -llt_.solve(f);
  const Vector prefix_unconstrained = prefix_of(unconstrained);
  {
    bool feasible = true;
    for (int r = 0; r < kRows && feasible; ++r) {
      const double value = row_value(r, unconstrained, prefix_unconstrained);
      feasible = value <= limit(r, +1) + tol && -value <= limit(r, -1) + tol;
    }
    if (feasible) {
      result.x = unconstrained;
      return result;
    }
  }

  // Working set: rows(k), sides(k), k < count; side_of(r) is 0 for a row not in it.
  Eigen::Matrix<int, N, 1> rows = Eigen::Matrix<int, N, 1>::Zero();
  Eigen::Matrix<int, N, 1> sides = Eigen::Matrix<int, N, 1>::Zero();
  Eigen::Matrix<int, kRows, 1> side_of = Eigen::Matrix<int, kRows, 1>::Zero();
  int count = 0;
  const auto add = [&](int row, int side) {
    rows(count) = row;
    sides(count) = side;
    side_of(row) = side;
    ++count;
  };
  // The start: a candidate plan clipped step by step, first to the rate limit, then so the angle
  // stays within the bound. That is feasible (0 is in both intervals since |u0| <= bound), and at
  // most one constraint per step is on its limit; those are the initial working set (a rate row
  // before the angle row of the same step: the two have the same normal for the first step, and a
  // step's x_i or prefix sum ending at i are independent of the other steps'). Of three
  // candidates the cheapest is kept: x_u itself; `warm`, the last plan (at 100 Hz with a 0.05 s
  // step the problem hardly changes from one call to the next, so its working set is usually the
  // answer); and the rate limit all the way in the direction of x_u's first step (a large error,
  // where x_u is a huge oscillating impulse that clips into a poor start).
  const auto clipped = [&](const Vector& wanted) {
    Vector out;
    double u = u0;
    for (int i = 0; i < N; ++i) {
      out(i) = std::clamp(std::clamp(wanted(i), -rate_limit, rate_limit), -bound - u, bound - u);
      u += out(i);
    }
    return out;
  };
  const auto cost = [&](const Vector& v) { return 0.5 * v.dot(h_ * v) + f.dot(v); };
  Vector x = clipped(unconstrained);
  double best = cost(x);
  const auto consider = [&](const Vector& candidate) {
    const Vector feasible = clipped(candidate);
    const double c = cost(feasible);
    if (c < best) {
      best = c;
      x = feasible;
    }
  };
  if (warm != nullptr) consider(*warm);
  consider(Vector::Constant(unconstrained(0) > 0.0 ? rate_limit : -rate_limit));
  {
    double u = u0;
    for (int i = 0; i < N; ++i) {
      u += x(i);
      if (std::abs(std::abs(x(i)) - rate_limit) <= tol) {
        add(i, x(i) > 0.0 ? 1 : -1);
      } else if (std::abs(std::abs(u) - bound) <= tol) {
        add(N + i, u > 0.0 ? 1 : -1);
      }
    }
  }
  result.converged = false;

  // S = N_w' H^-1 N_w of the working set's normals N_w, padded with the identity.
  const auto schur_of_working_set = [&]() {
    Matrix s = Matrix::Identity();
    for (int k = 0; k < count; ++k) {
      for (int l = 0; l < count; ++l) s(k, l) = sides(k) * sides(l) * gram_(rows(k), rows(l));
    }
    return Eigen::LLT<Matrix>(s);
  };
  const double scale = 1.0 + unconstrained.cwiseAbs().maxCoeff();

  for (int iteration = 1; iteration <= max_iterations; ++iteration) {
    result.iterations = iteration;
    // The minimum on the working set: x_w = x_u - H^-1 N_w lambda with S lambda = N_w' x_u - b.
    const Eigen::LLT<Matrix> schur = schur_of_working_set();
    if (schur.info() != Eigen::Success) break;  // degenerate: keep the feasible x
    Vector rhs = Vector::Zero();
    for (int k = 0; k < count; ++k) {
      rhs(k) = sides(k) * row_value(rows(k), unconstrained, prefix_unconstrained) -
               limit(rows(k), sides(k));
    }
    const Vector lambda = schur.solve(rhs);
    Vector on_set = unconstrained;
    double magnitude = scale;  // of the terms of x_u - H^-1 N_w lambda
    for (int k = 0; k < count; ++k) {
      const auto column = hinv_normals_.col(rows(k));
      on_set -= lambda(k) * sides(k) * column;
      magnitude += std::abs(lambda(k)) * column.cwiseAbs().maxCoeff();
    }
    const Vector step = on_set - x;

    // With large errors x_w is a small difference of large terms, so "no step left" is judged
    // against their size: the free components are that accurate, the active ones exact (the
    // refinement after the loop).
    if (step.cwiseAbs().maxCoeff() <= 1e-12 * magnitude) {
      // At the working set's minimum: optimal when no multiplier is negative, else drop the most
      // negative one (its constraint pulls the wrong way).
      int worst = -1;
      double largest = 0.0;  // a loop, not head(count): GCC 12 -O3 warns on the dynamic block
      for (int k = 0; k < count; ++k) largest = std::max(largest, std::abs(lambda(k)));
      double most_negative = -1e-12 * (1.0 + largest);
      for (int k = 0; k < count; ++k) {
        if (lambda(k) < most_negative) {
          most_negative = lambda(k);
          worst = k;
        }
      }
      // x stays as it is (feasible exactly); on_set differs from it by rounding only.
      if (worst < 0) {
        result.converged = true;
        break;
      }
      // The order of the working set does not matter: the last entry takes the dropped one's place.
      side_of(rows(worst)) = 0;
      --count;
      rows(worst) = rows(count);
      sides(worst) = sides(count);
      continue;
    }

    // Go as far towards the working set's minimum as the other constraints allow.
    const Vector prefix_x = prefix_of(x);
    const Vector prefix_step = prefix_of(step);
    double alpha = 1.0;
    int blocking_row = -1, blocking_side = 0;
    for (int r = 0; r < kRows; ++r) {
      if (side_of(r) != 0) continue;  // in the working set: the step keeps it where it is
      // The first step's rate row and angle row have the same normal: one in the working set
      // holds the other too (the step along it is rounding only).
      if ((r == 0 && side_of(N) != 0) || (r == N && side_of(0) != 0)) continue;
      const double value = row_value(r, x, prefix_x);
      const double rate = row_value(r, step, prefix_step);
      for (int side = -1; side <= 1; side += 2) {
        const double towards = side * rate;
        if (towards <= 1e-12 * magnitude) continue;  // parallel to the constraint, to rounding
        const double reach = std::max(limit(r, side) - side * value, 0.0) / towards;
        if (reach < alpha) {
          alpha = reach;
          blocking_row = r;
          blocking_side = side;
        }
      }
    }
    x += alpha * step;
    if (blocking_row >= 0 && count < N) add(blocking_row, blocking_side);
  }
  // Put x back onto its active constraints, which rounding in x_u - H^-1 N_w lambda has moved it
  // off by up to 1e-16 |x_u|: the H-metric projection onto them, twice (the residual, and with it
  // the correction, is small, so its own rounding is negligible).
  if (count > 0) {
    const Eigen::LLT<Matrix> schur = schur_of_working_set();
    for (int pass = 0; pass < 2 && schur.info() == Eigen::Success; ++pass) {
      const Vector prefix = prefix_of(x);
      Vector residual = Vector::Zero();
      for (int k = 0; k < count; ++k) {
        residual(k) = sides(k) * row_value(rows(k), x, prefix) - limit(rows(k), sides(k));
      }
      const Vector mu = schur.solve(residual);
      for (int k = 0; k < count; ++k) x -= mu(k) * sides(k) * hinv_normals_.col(rows(k));
    }
    for (int k = 0; k < count; ++k) {
      if (rows(k) < N) x(rows(k)) = sides(k) * rate_limit;  // a step limit can be met exactly
    }
  }
  result.x = x;
  result.active = count;
  return result;
}

}  // namespace mpc

template <int Np, int Nc>
BasicMpcSteering<Np, Nc>::BasicMpcSteering(const SteeringGeometry& geometry,
                                           const MpcConfig& config)
    : geometry_(geometry), config_(config) {
  mpc::validate(geometry_, config_);
}

template <int Np, int Nc>
void BasicMpcSteering<Np, Nc>::reset(double steer_rad) {
  last_ = std::isfinite(steer_rad) ? steer_rad : 0.0;
  plan_.setZero();
}

template <int Np, int Nc>
void BasicMpcSteering<Np, Nc>::rebuild(double speed_mps) {
  const mpc::ErrorModel m =
      mpc::discretise(speed_mps, geometry_.wheelbase_m, geometry_.lead_m,
                      config_.actuator_time_constant_s, config_.sample_time_s);
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  a.topLeftCorner<3, 3>() = m.a;
  a.topRightCorner<3, 1>() = m.b;
  a(3, 3) = 1.0;
  Eigen::Vector4d b;
  b << m.b, 1.0;
  // Outputs: the lateral errors of the controlled point and of the drive axle (e_y - d e_theta),
  // the heading error and the command in force during the step, u(k+j-1).
  Eigen::Matrix4d c = Eigen::Matrix4d::Zero();
  c(0, 0) = 1.0;
  c(1, 0) = 1.0;
  c(1, 1) = -geometry_.lead_m;
  c(2, 1) = 1.0;
  c(3, 3) = 1.0;
  const Eigen::Vector4d q(config_.lateral_weight_per_m2, config_.axle_lateral_weight_per_m2,
                          config_.heading_weight_per_rad2, config_.steer_weight_per_rad2);
  const Eigen::Matrix4d stage = c.transpose() * q.asDiagonal() * c;  // C' Q C on chi

  // Responses A^m B of the augmented state to one increment, m = 0..Np-1.
  Eigen::Matrix<double, 4, Np> response;
  Eigen::Vector4d g = b;
  for (int m_step = 0; m_step < Np; ++m_step) {
    response.col(m_step) = g;
    g = a * g;
  }
  // Accumulate H and F one predicted step at a time instead of forming Psi and Theta (4 Np rows):
  // chi(k+j) = A^j chi + Theta_j DeltaU, Theta_j's column i = A^(j-1-i) B for i < min(j, Nc).
  Eigen::Matrix<double, Nc, Nc> h =
      config_.increment_weight_per_rad2 * Eigen::Matrix<double, Nc, Nc>::Identity();
  Eigen::Matrix<double, Nc, 4> f = Eigen::Matrix<double, Nc, 4>::Zero();
  Eigen::Matrix4d a_power = Eigen::Matrix4d::Identity();
  for (int j = 1; j <= Np; ++j) {
    a_power = a * a_power;
    Eigen::Matrix<double, 4, Nc> theta_j = Eigen::Matrix<double, 4, Nc>::Zero();
    for (int i = 0; i < std::min(j, Nc); ++i) theta_j.col(i) = response.col(j - 1 - i);
    const Eigen::Matrix<double, Nc, 4> weighted = theta_j.transpose() * stage;
    h.noalias() += weighted * theta_j;
    f.noalias() += weighted * a_power;
  }
  // H is positive definite by construction (r > 0); a failure would keep the old model.
  if (qp_.set_hessian(h)) {
    f_ = f;
    built_ = true;
    info_.model_speed_mps = speed_mps;
    ++info_.rebuilds;
  }
}

template <int Np, int Nc>
double BasicMpcSteering<Np, Nc>::steer(const LineTracking& error, double speed_mps,
                                       double measured_steer_rad, double dt_s) {
  const double bound = geometry_.max_steer_rad;
  const double dt = std::isfinite(dt_s) ? std::max(dt_s, 0.0) : 0.0;
  if (!std::isfinite(error.lateral_m) || !std::isfinite(error.heading_rad) || dt <= 0.0) {
    return last_;  // nothing to act on: hold the wheel where it was commanded
  }
  const double v =
      std::max(std::isfinite(speed_mps) ? speed_mps : 0.0, config_.min_model_speed_mps);
  if (!built_ ||
      std::abs(v - info_.model_speed_mps) > config_.model_speed_tolerance * info_.model_speed_mps) {
    rebuild(v);
  }
  const double u_prev = std::clamp(last_, -bound, bound);
  Augmented chi;
  chi << error.lateral_m, error.heading_rad,
      std::isfinite(measured_steer_rad) ? measured_steer_rad : u_prev, u_prev;
  const Increments f = f_ * chi;
  const double rate_per_step = geometry_.max_steer_rate_radps * config_.sample_time_s;
  const typename mpc::IncrementQp<Nc>::Result r =
      qp_.solve(f, u_prev, bound, rate_per_step, config_.max_qp_iterations, &plan_);
  plan_ = r.x;
  info_.iterations = r.iterations;
  info_.active = r.active;
  info_.converged = r.converged;

  const double share = std::min(dt / config_.sample_time_s, 1.0);
  // Both clamps only guard against rounding: u_prev and u_prev + plan_(0) are within the limits,
  // and so is every point between them.
  const double step = geometry_.max_steer_rate_radps * dt;
  const double u = u_prev + std::clamp(share * plan_(0), -step, step);
  last_ = std::clamp(u, -bound, bound);
  return last_;
}

extern template class BasicMpcSteering<kMpcPredictionSteps, kMpcControlSteps>;

}  // namespace forklift::control
