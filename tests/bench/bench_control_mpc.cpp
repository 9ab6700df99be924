// MpcSteering per call, what the 100 Hz loop pays: tracking near the line (the unconstrained
// QP, one LLT solve), far off it (rate and angle limits active, warm-started from the last plan),
// the same from a cold start, and a call that also rebuilds H and F for a new speed.
#include <benchmark/benchmark.h>

#include <cmath>

#include "control/mpc_steering.hpp"
#include "control/steering.hpp"

namespace {

using forklift::control::MpcConfig;
using forklift::control::MpcSteering;
using forklift::control::SteeringGeometry;

constexpr double kDt = 0.01;

// Small errors, varying so the solve is not the same each time; the command fed back as the
// measured wheel.
void BM_MpcSteer_Tracking(benchmark::State& state) {
  MpcSteering mpc(SteeringGeometry{}, MpcConfig{});
  mpc.reset(0.0);
  double u = 0.0;
  int i = 0;
  for (auto _ : state) {
    const double phase = 0.01 * (i++ & 1023);
    u = mpc.steer({0.004 * std::sin(phase), 0.002 * std::cos(phase), 0.0}, 0.4, u, kDt);
    benchmark::DoNotOptimize(u);
  }
  state.counters["qp_iterations"] = mpc.last_solve().iterations;
}
BENCHMARK(BM_MpcSteer_Tracking);

// 1 m off the line and turning away: the increments sit on the rate limit and the angle on its
// bound; warm-started, as in the loop.
void BM_MpcSteer_Constrained(benchmark::State& state) {
  MpcSteering mpc(SteeringGeometry{}, MpcConfig{});
  mpc.reset(0.3);
  int i = 0;
  for (auto _ : state) {
    const double phase = 0.01 * (i++ & 1023);
    benchmark::DoNotOptimize(mpc.steer({-1.0 - 0.1 * std::sin(phase), -0.2, 0.0}, 0.4, 0.3, kDt));
  }
  state.counters["qp_iterations"] = mpc.last_solve().iterations;
  state.counters["active"] = mpc.last_solve().active;
}
BENCHMARK(BM_MpcSteer_Constrained);

// The same from a cold start every call (reset drops the last plan): the first call after a
// reset, the QP's worst case here.
void BM_MpcSteer_ConstrainedCold(benchmark::State& state) {
  MpcSteering mpc(SteeringGeometry{}, MpcConfig{});
  int i = 0;
  for (auto _ : state) {
    mpc.reset(0.3);
    const double phase = 0.01 * (i++ & 1023);
    benchmark::DoNotOptimize(mpc.steer({-1.0 - 0.1 * std::sin(phase), -0.2, 0.0}, 0.4, 0.3, kDt));
  }
  state.counters["qp_iterations"] = mpc.last_solve().iterations;
}
BENCHMARK(BM_MpcSteer_ConstrainedCold);

// Speed alternating by 10 %: every call rebuilds the model, H, F and H's factor (accelerating,
// the loop sees this about every 3 % of speed change).
void BM_MpcSteer_Rebuild(benchmark::State& state) {
  MpcSteering mpc(SteeringGeometry{}, MpcConfig{});
  mpc.reset(0.0);
  double u = 0.0;
  int i = 0;
  for (auto _ : state) {
    const double speed = (i++ & 1) != 0 ? 0.44 : 0.4;
    u = mpc.steer({0.004, 0.002, 0.0}, speed, u, kDt);
    benchmark::DoNotOptimize(u);
  }
  state.counters["rebuilds"] = mpc.last_solve().rebuilds;
}
BENCHMARK(BM_MpcSteer_Rebuild);

}  // namespace
