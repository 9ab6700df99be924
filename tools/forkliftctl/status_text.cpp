#include "forkliftctl/status_text.hpp"

#include <fmt/format.h>

namespace forkliftctl {

namespace {
double num(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : 0.0;
}
std::string str(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "?";
}
}  // namespace

std::string status_text(const nlohmann::json& s) {
  std::string out;
  const auto& d = s.value("daemon", nlohmann::json::object());
  const auto& l = s.value("loop", nlohmann::json::object());
  const auto& v = s.value("vehicle", nlohmann::json::object());
  const auto& c = s.value("command", nlohmann::json::object());
  out += fmt::format("forkliftd {}  phase {}  hold: {}  up {:.1f} s\n", str(d, "version"),
                     str(d, "phase"), str(d, "hold"), num(d, "uptime_s"));
  const auto& wl = l.value("wake_lateness_us", nlohmann::json::object());
  const auto& ex = l.value("exec_us", nlohmann::json::object());
  out += fmt::format(
      "loop      {:.0f} Hz  cycles {:.0f}  overruns {:.0f}  skipped {:.0f}  loop allocations "
      "{:.0f}\n",
      num(l, "rate_hz"), num(l, "cycles"), num(l, "overruns"), num(l, "skipped_cycles"),
      num(l, "loop_heap_allocations"));
  out += fmt::format(
      "          wake lateness p50 {:.0f} p99 {:.0f} max {:.0f} us   exec p50 {:.0f} "
      "p99 {:.0f} max {:.0f} us\n",
      num(wl, "p50"), num(wl, "p99"), num(wl, "max"), num(ex, "p50"), num(ex, "p99"),
      num(ex, "max"));
  const auto& sf = s.value("safety", nlohmann::json::object());
  out += fmt::format("safety    {}  reason: {}  relay {}  beacon {}  mast inhibited {}\n",
                     str(sf, "state"), str(sf, "reason"), sf.value("relay_enable", false),
                     sf.value("beacon", false), sf.value("mast_inhibited", false));
  out += fmt::format("truck     mode {}  reason {}  enabled {}  e-stop {}  override {}\n",
                     str(v, "mode"), str(v, "reason"), v.value("enabled", false),
                     v.value("estop", false), v.value("override_active", false));
  out += fmt::format(
      "          speed {:+.3f} m/s  steer {:+.1f} deg  yaw rate {:+.3f} rad/s  "
      "feedback age {:.3f} s\n",
      num(v, "speed_mps"), num(v, "steer_deg"), num(v, "yaw_rate_radps"), num(v, "feedback_age_s"));
  out += fmt::format("          mast {:.3f} m  tilt {:+.1f} deg\n", num(v, "mast_height_m"),
                     num(v, "mast_tilt_deg"));
  const auto& o = v.value("odometry", nlohmann::json::object());
  out += fmt::format("odometry  x {:+.3f} m  y {:+.3f} m  yaw {:+.1f} deg  travelled {:.3f} m\n",
                     num(o, "x_m"), num(o, "y_m"), num(o, "yaw_deg"), num(o, "distance_m"));
  const auto& m = s.value("mission", nlohmann::json::object());
  if (!m.empty()) {
    out += fmt::format("mission   {} {}  for {:.1f} s  controller {}  missions {:.0f}\n",
                       str(m, "state"), str(m, "phase"), num(m, "for_s"), str(m, "controller"),
                       num(m, "missions"));
    if (m.contains("failure")) {
      out += fmt::format("          failed in {}: {}\n", str(m["failure"], "state"),
                         str(m["failure"], "reason"));
    }
    if (m.contains("pallet")) {
      const auto& p = m["pallet"];
      out += fmt::format(
          "          pallet ({}) x {:+.3f} y {:+.3f} m yaw {:+.2f} deg  sigma {:.1f} mm / {:.2f} "
          "deg  tips to face {:.2f} m  cross-track {:+.1f} mm\n",
          str(p, "type"), num(p, "x_m"), num(p, "y_m"), num(p, "yaw_deg"),
          1000.0 * num(p, "lateral_sigma_m"), num(p, "yaw_sigma_deg"), num(m, "tips_to_face_m"),
          1000.0 * num(m, "cross_track_m"));
    }
    if (m.contains("truck_bed")) {
      const auto& b = m["truck_bed"];
      out += fmt::format("          truck bed height {:.3f} m (sigma {:.1f} mm)  edge {:.3f} m  yaw "
                         "{:+.2f} deg\n",
                         num(b, "height_m"), 1000.0 * num(b, "height_sigma_m"), num(b, "edge_m"),
                         num(b, "yaw_deg"));
    }
  }
  out += fmt::format(
      "command   jog {:.1f} s left  speed {:+.2f} m/s  steer {:+.1f} deg  lift "
      "{:+.2f} m/s  tilt {:+.1f} deg\n",
      num(c, "jog_remaining_s"), num(c, "speed_mps"), num(c, "steer_deg"), num(c, "lift_mps"),
      num(c, "tilt_deg"));
  nlohmann::json devices = s.value("devices", nlohmann::json::object());
  const nlohmann::json lidars = devices.value("lidars", nlohmann::json::object());
  devices.erase("lidars");
  const nlohmann::json gpio = devices.value("gpio", nlohmann::json());
  const nlohmann::json mast = devices.value("mast_sensor", nlohmann::json());
  devices.erase("gpio");
  devices.erase("mast_sensor");
  if (gpio.is_object()) {
    const auto& e = gpio.value("estop", nlohmann::json::object());
    const auto& r = gpio.value("relay", nlohmann::json::object());
    out += fmt::format(
        "gpio      e-stop {} ({}{})  presses {:.0f}  read errors {:.0f}   relay {} {} line {}{}\n",
        e.value("pressed", true) ? "PRESSED" : "released", str(e, "url"),
        e.value("read_failed", false) ? ", READ FAILED" : "", num(e, "presses"),
        num(e, "read_errors"), str(r, "mode"), str(r, "url"), r.value("line", false),
        r.value("failed", false) ? " WRITE FAILED" : "");
  } else {
    out += "gpio      not configured: no e-stop input or enable relay of forkliftd's own\n";
  }
  if (mast.is_object()) {
    out += fmt::format(
        "mast sensor {} {}  height {:.3f} m  tilt {:+.2f} deg  load {:.0f} kg  age {}  "
        "timeouts {:.0f} crc {:.0f} exceptions {:.0f}\n",
        str(mast, "url"), mast.value("fresh", false) ? "fresh" : "STALE (mast inhibited)",
        num(mast, "lift_height_m"), num(mast, "tilt_deg"), num(mast, "load_mass_kg"),
        mast["age_s"].is_number() ? fmt::format("{:.3f} s", mast["age_s"].get<double>())
                                  : std::string("-"),
        num(mast, "timeouts"), num(mast, "crc_errors"), num(mast, "exceptions"));
  }
  for (const auto& [name, lidar] : lidars.items()) {
    const auto& err = lidar.value("errors", nlohmann::json::object());
    const auto& clk = lidar.value("clock", nlohmann::json::object());
    out += fmt::format(
        "lidar     {:<5} {} {}{}  {:.1f} Hz  scans {:.0f}  points {:.0f}/{:.0f}  errors: checksum "
        "{:.0f} malformed {:.0f} dropped {:.0f} timeouts {:.0f} reconnects {:.0f}  clock offset "
        "{:.1f} ms drift {:+.1f} ppm\n",
        name, str(lidar, "url"), str(lidar, "state"),
        lidar.value("stalled", false) ? " STALLED" : "", num(lidar, "scan_rate_hz"),
        num(lidar, "scans"), num(lidar, "valid_points"), num(lidar, "points"), num(err, "checksum"),
        num(err, "malformed"), num(err, "dropped"), num(err, "timeouts"), num(err, "reconnects"),
        num(clk, "offset_ms"), num(clk, "drift_ppm"));
  }
  for (const auto& [name, dev] : devices.items()) {
    out += fmt::format(
        "device    {} ({}): tx {:.0f} rx {:.0f} accepted {:.0f}  rejected: crc {:.0f} counter "
        "{:.0f} length {:.0f} range {:.0f} id {:.0f}  lost {:.0f}  tx failed {:.0f}  bus-off {}\n",
        name, str(dev, "url"), num(dev, "tx_frames"), num(dev, "rx_frames"), num(dev, "accepted"),
        num(dev, "bad_crc"), num(dev, "repeated_counter"), num(dev, "wrong_length"),
        num(dev, "out_of_range"), num(dev, "unknown_id"), num(dev, "lost_frames"),
        num(dev, "tx_failed"), dev.value("bus_off", false));
  }
  if (s.contains("sim") && s["sim"].contains("truck")) {
    const auto& t = s["sim"]["truck"];
    out += fmt::format(
        "sim truck x {:+.3f} m  y {:+.3f} m  yaw {:+.1f} deg  speed {:+.3f} m/s  "
        "mode {}  reason {}\n",
        num(t, "x_m"), num(t, "y_m"), num(t, "yaw_deg"), num(t, "speed_mps"), str(t, "mode"),
        str(t, "reason"));
  }
  return out;
}

}  // namespace forkliftctl
