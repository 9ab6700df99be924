#include "app/status_json.hpp"

#include <cmath>

#include "forklift_version.hpp"
#include "geometry/pose2.hpp"
#include "hal/clock.hpp"

namespace forklift::app {

namespace {

using geometry::kRadToDeg;

nlohmann::json summary(const core::StatSummary& s) {
  return {{"p50", s.p50},   {"p99", s.p99},       {"max", s.max},    {"min", s.min},
          {"mean", s.mean}, {"stddev", s.stddev}, {"count", s.count}};
}

nlohmann::json histogram(const std::array<std::uint64_t, core::LatencyHistogram::kBucketCount>& h) {
  nlohmann::json buckets = nlohmann::json::array();
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double upper = core::LatencyHistogram::upper_bound_us(i);
    buckets.push_back(
        {{"le_us", std::isfinite(upper) ? nlohmann::json(upper) : nlohmann::json("inf")},
         {"count", h[i]}});
  }
  return buckets;
}

nlohmann::json gpio_json(const Config& config, const SafetyIoStatus& io) {
  if (!config.gpio.configured) return nullptr;
  const estop::EstopStatus& e = io.estop;
  nlohmann::json out = {{"estop",
                         {{"url", config.gpio.estop},
                          {"pressed", e.pressed},
                          {"raw_pressed", e.raw_pressed},
                          {"read_failed", e.read_failed},
                          {"read_errors", e.read_errors},
                          {"presses", e.presses},
                          {"pulses", e.pulses}}},
                        {"relay",
                         {{"url", config.gpio.relay},
                          {"mode", config.gpio.relay_pulsed ? "pulsed" : "level"},
                          {"line", io.relay_line},
                          {"failed", io.relay_failed},
                          {"write_errors", io.relay_write_errors}}},
                        {"output_write_errors", io.output_write_errors}};
  if (io.beacon_configured) out["beacon"] = {{"url", config.gpio.beacon}};
  if (io.horn_configured) out["horn"] = {{"url", config.gpio.horn}, {"on", io.horn}};
  return out;
}

nlohmann::json mast_sensor_json(const StatusContext& ctx, const LoopStatus& st) {
  if (!st.io.mast_sensor_configured) return nullptr;
  const mast_sensor::MastSensorSample& m = st.io.mast_sensor;
  const auto age = [](double a) { return a >= 0.0 ? nlohmann::json(a) : nlohmann::json(nullptr); };
  return {{"url", ctx.devices.mast_sensor_url},
          {"has_reading", m.has_reading},
          {"healthy", m.has_reading && m.reading.healthy},
          {"age_s", age(st.io.mast_sensor_age_s)},
          {"fresh", st.io.mast_sensor_fresh},
          {"lift_height_m", m.reading.lift_height_m},
          {"tilt_deg", m.reading.tilt_rad * kRadToDeg},
          {"load_pressure_bar", m.reading.load_pressure_bar},
          {"load_mass_kg", m.reading.load_mass_kg},
          {"status_word", m.reading.status_word},
          {"cycles", m.cycles},
          {"requests", m.requests},
          {"timeouts", m.timeouts},
          {"crc_errors", m.crc_errors},
          {"exceptions", m.exceptions},
          {"other_errors", m.other_errors},
          {"last_exception", m.last_exception},
          {"consecutive_failed_cycles", m.consecutive_failed_cycles}};
}

}  // namespace

nlohmann::json mission_to_json(const LoopStatus& st) {
  const mission::MissionStatus& m = st.mission;
  const mission::Directive& d = m.directive;
  nlohmann::json out = {{"state", mission::to_string(m.state)},
                        {"phase", mission::to_string(m.phase)},
                        {"active", st.mission_active},
                        {"missions", m.missions},
                        {"for_s", m.missions > 0 ? st.stamp_s - m.state_since_s : 0.0},
                        {"controller", m.controller},
                        {"directive",
                         {{"action", mission::to_string(d.action)},
                          {"support", mission::to_string(d.support)},
                          {"voi", {d.voi.x_m, d.voi.y_m, d.voi_radius_m}}}},
                        {"carrying", m.carrying},
                        {"tips_to_face_m", m.tips_to_face_m},
                        {"cross_track_m", m.cross_track_m},
                        {"heading_error_deg", m.heading_error_rad * kRadToDeg},
                        {"tine_target_m", m.tine_target_m},
                        {"plans", m.plans},
                        {"manoeuvre_cusps", m.manoeuvre_cusps},
                        {"align_attempts", m.align_attempts},
                        {"detections",
                         {{"pallet", st.pallet_detections},
                          {"bed", st.bed_detections},
                          {"unplaced", st.unplaced_detections}}}};
  if (m.state == mission::State::kFailed || m.state == mission::State::kAborted) {
    out["failure"] = {{"reason", m.failure}, {"state", mission::to_string(m.failed_in)}};
  }
  if (m.pallet_estimate) {
    out["pallet"] = {{"x_m", m.pallet.x_m},
                     {"y_m", m.pallet.y_m},
                     {"yaw_deg", m.pallet.yaw_rad * kRadToDeg},
                     {"type", m.pallet_type},
                     {"slot_line", {{"x_m", m.slot_line.x_m}, {"y_m", m.slot_line.y_m}}},
                     {"lateral_sigma_m", m.pallet_lateral_sigma_m},
                     {"yaw_sigma_deg", m.pallet_yaw_sigma_rad * kRadToDeg},
                     {"slot_band_m", {m.batch_slot_bottom_m, m.batch_slot_top_m}},
                     {"updates",
                      {{"accepted", m.pallet_accepted},
                       {"rejected", m.pallet_rejected},
                       {"restarts", m.pallet_reinitialised}}}};
  }
  if (m.bed_estimate) {
    out["truck_bed"] = {{"height_m", m.bed_height_m},
                        {"height_sigma_m", m.bed_height_sigma_m},
                        {"edge_m", m.bed_edge_m},
                        {"yaw_deg", m.bed_yaw_rad * kRadToDeg},
                        {"updates", {{"accepted", m.bed_accepted}, {"rejected", m.bed_rejected}}}};
  }
  if (m.has_calibration || d.action == mission::Action::kCalibrate) {
    const estimation::MountCalibration& c = m.calibration;
    out["calibration"] = {{"done", m.has_calibration},
                          {"observations", m.calibration_observations},
                          {"delta_yaw_deg", c.delta_yaw_rad * kRadToDeg},
                          {"delta_yaw_sigma_deg", c.yaw_sigma_rad * kRadToDeg},
                          {"delta_y_m", c.delta_y_m},
                          {"delta_y_sigma_m", c.y_sigma_m},
                          {"used", c.observations_used},
                          {"rejected", c.observations_rejected},
                          {"variance_factor", c.variance_factor},
                          {"yaw_observable", c.yaw_observable},
                          {"lateral_observable", c.lateral_observable},
                          {"observable", c.observable}};
  }
  out["tine_mount"] = {{"x_m", st.tine_mount.x_m},
                       {"y_m", st.tine_mount.y_m},
                       {"z_m", st.tine_mount.z_m},
                       {"yaw_deg", st.tine_mount.yaw_rad * kRadToDeg}};
  if (d.action == mission::Action::kPlace && m.missions > 0) {
    out["set_down_target"] = {{"x_m", m.set_down_target.x_m},
                              {"y_m", m.set_down_target.y_m},
                              {"yaw_deg", m.set_down_target.yaw_rad * kRadToDeg}};
  }
  return out;
}

nlohmann::json loop_stats_to_json(const core::LoopStatsSnapshot& s) {
  return {{"cycles", s.cycles},
          {"period_us", s.period_us},
          {"overruns", s.overruns},
          {"skipped_cycles", s.skipped_cycles},
          {"loop_heap_allocations", s.loop_heap_allocations},
          {"wake_lateness_us", summary(s.wake_lateness_us)},
          {"exec_us", summary(s.exec_us)},
          {"wake_lateness_histogram", histogram(s.lateness_histogram)},
          {"exec_histogram", histogram(s.exec_histogram)}};
}

nlohmann::json status_to_json(const StatusContext& ctx, const LoopStatus& st,
                              const core::LoopStatsSnapshot& stats) {
  const double now = hal::MonotonicClock().now();
  const vehicle::VehicleFeedback& fb = st.feedback;
  nlohmann::json loop = loop_stats_to_json(stats);
  loop.erase("wake_lateness_histogram");
  loop.erase("exec_histogram");
  loop["rate_hz"] = ctx.config.loop.rate_hz;
  loop["rt"] = {{"fifo_requested", ctx.rt.fifo_requested},
                {"fifo_obtained", ctx.rt.fifo_obtained},
                {"priority", ctx.rt.priority},
                {"affinity_obtained", ctx.rt.affinity_obtained},
                {"cpus", ctx.rt.cpus},
                {"memory_locked", ctx.rt.memory_locked},
                {"preempt_rt", ctx.rt.preempt_rt}};

  nlohmann::json out;
  out["daemon"] = {{"version", kVersion},
                   {"config", ctx.config.path},
                   {"phase", to_string(st.phase)},
                   {"hold", safety::to_string(st.safety_reason)},
                   {"uptime_s", now - ctx.started_s}};
  out["loop"] = loop;
  out["safety"] = {{"state", safety::to_string(st.safety_state)},
                   {"reason", safety::to_string(st.safety_reason)},
                   {"relay_enable", st.relay_enable},
                   {"beacon", st.beacon},
                   {"mast_inhibited", st.mast_inhibited},
                   {"clamped_ticks", st.clamped},
                   {"late_cycles", st.late_cycles},
                   {"since_s", st.safety_since_s},
                   {"for_s", st.stamp_s - st.safety_since_s}};
  out["vehicle"] = {
      {"mode", vehicle::to_string(fb.system.mode)},
      {"reason", vehicle::to_string(fb.system.reason)},
      {"estop", fb.system.estop},
      {"override_active", fb.system.override_active},
      {"override_latched", fb.system.override_latched},
      {"enabled", st.enable_sent},
      {"speed_mps", fb.wheel.speed_mps},
      {"encoder_ticks", fb.wheel.encoder_ticks},
      {"steer_deg", fb.steering.angle_rad * kRadToDeg},
      {"steer_cmd_deg", fb.steering.commanded_angle_rad * kRadToDeg},
      {"yaw_rate_radps", fb.yaw.yaw_rate_radps},
      {"mast_height_m", fb.mast.height_m},
      {"mast_tilt_deg", fb.mast.tilt_angle_rad * kRadToDeg},
      {"lift_mps", fb.mast.lift_velocity_mps},
      {"last_command_age_s", fb.system.last_command_age_s},
      {"feedback_age_s", fb.wheel_rx_s > 0.0 ? now - fb.wheel_rx_s : -1.0},
      {"odometry",
       {{"x_m", st.odometry.x_m},
        {"y_m", st.odometry.y_m},
        {"yaw_deg", st.odometry.yaw_rad * kRadToDeg},
        {"distance_m", st.odometry_distance_m},
        {"sigma_xy_m", std::sqrt(st.odometry_covariance(0, 0) + st.odometry_covariance(1, 1))},
        {"sigma_yaw_deg", std::sqrt(st.odometry_covariance(2, 2)) * kRadToDeg},
        {"gyro_bias_dps", st.gyro_bias_radps * kRadToDeg}}}};
  out["mission"] = mission_to_json(st);
  out["command"] = {{"jog_remaining_s", st.jog_remaining_s},
                    {"speed_mps", st.setpoint.motion ? st.setpoint.speed_mps : 0.0},
                    {"steer_deg", st.setpoint.steer_rad * kRadToDeg},
                    {"lift_mps", st.setpoint.lift_mps},
                    {"tilt_deg", st.setpoint.tilt_rad * kRadToDeg},
                    {"operator_commands", st.operator_commands},
                    {"dropped", st.commands_dropped}};
  const vehicle::LinkHealth& h = st.health;
  out["devices"]["vehicle_can"] = {{"url", ctx.config.vehicle.can},
                                   {"tx_frames", st.bus.tx_frames},
                                   {"rx_frames", st.bus.rx_frames},
                                   {"tx_dropped", st.bus.tx_dropped},
                                   {"rx_dropped", st.bus.rx_dropped},
                                   {"error_events", st.bus.error_events},
                                   {"bus_off", st.bus.bus_off || h.bus_off},
                                   {"bus_off_held", st.bus_off_held},
                                   {"bus_off_episodes", st.bus_off_episodes},
                                   {"bus_off_flapping", st.bus_off_flapping},
                                   {"accepted", h.accepted},
                                   {"bad_crc", h.bad_crc},
                                   {"wrong_length", h.wrong_length},
                                   {"out_of_range", h.out_of_range},
                                   {"unknown_id", h.unknown_id},
                                   {"repeated_counter", h.repeated_counter},
                                   {"lost_frames", h.lost_frames},
                                   {"foreign_commands", h.foreign_commands},
                                   {"tx_failed", h.tx_failed},
                                   {"controller_problems", h.controller_problems},
                                   {"tx_timeouts", h.tx_timeouts}};
  nlohmann::json lidars = ctx.lidars.status_json();
  for (const LidarSection& l : ctx.config.lidars) {
    const std::size_t slot = lidar_slot(l.name);
    if (slot >= kMaxLidars || !lidars.contains(l.name)) continue;
    const LidarLoopState& ls = st.lidars[slot];
    lidars[l.name]["scan_rate_hz"] = ls.rate_hz;
    lidars[l.name]["scans_taken"] = ls.scans;
    lidars[l.name]["points"] = ls.points;
    lidars[l.name]["valid_points"] = ls.valid_points;
    lidars[l.name]["scan_age_s"] = ls.scans > 0 ? now - ls.last_arrival_s : -1.0;
    lidars[l.name]["last_scan_s"] = ls.last_arrival_s;  // loop time, as safety.since_s
  }
  out["devices"]["lidars"] = lidars;
  out["devices"]["gpio"] = gpio_json(ctx.config, st.io);
  out["devices"]["mast_sensor"] = mast_sensor_json(ctx, st);
  if (ctx.devices.sim) out["sim"] = ctx.devices.sim->status_json();
  return out;
}

}  // namespace forklift::app
