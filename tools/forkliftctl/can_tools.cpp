#include "forkliftctl/can_tools.hpp"

#include <fmt/format.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <thread>

#include "core/loop_executor.hpp"
#include "hal/clock.hpp"
#include "hal/input_file.hpp"
#include "hal/linux/socketcan_bus.hpp"
#include "sim/dbw_gateway.hpp"
#include "sim/forklift_model.hpp"
#include "vehicle/candump_log.hpp"
#include "vehicle/codec.hpp"

namespace forkliftctl {

namespace {

std::atomic<bool> g_interrupted{false};

void on_signal(int /*signal*/) {
  g_interrupted.store(true);
}

void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

std::unique_ptr<forklift::hal::SocketCanBus> open_bus(const std::string& iface) {
  auto bus = forklift::hal::SocketCanBus::open(iface);
  if (!bus.ok()) {
    throw std::runtime_error(fmt::format("cannot open CAN interface {}: {} ({}, errno {})", iface,
                                         bus.error().what, forklift::to_string(bus.error().code),
                                         bus.error().sys_errno));
  }
  return std::move(bus.value());
}

}  // namespace

int can_monitor(const std::string& iface, std::uint64_t max_frames, double max_seconds) {
  auto bus = open_bus(iface);
  install_signal_handlers();
  const double start = forklift::hal::MonotonicClock().now();
  std::uint64_t frames = 0;
  while (!g_interrupted.load() && (max_frames == 0 || frames < max_frames) &&
         (max_seconds <= 0.0 || forklift::hal::MonotonicClock().now() - start < max_seconds)) {
    auto event = bus->receive();
    if (!event.ok()) {
      std::cerr << "forkliftctl: receive failed: " << event.error().what << '\n';
      return 1;
    }
    if (!event->has_value()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    const forklift::hal::CanEvent& ev = **event;
    if (ev.type == forklift::hal::CanEvent::Type::kError) {
      std::cout << fmt::format("{:.6f} error: {}\n", ev.error.stamp_s,
                               forklift::hal::to_string(ev.error.kind));
    } else {
      ++frames;
      std::cout << fmt::format("{:.6f} {}\n", ev.frame.stamp_s,
                               forklift::vehicle::describe(ev.frame));
    }
    std::cout.flush();
  }
  return 0;
}

int can_check(const std::string& log_path) {
  if (auto problem = forklift::hal::input_file_problem(log_path, "candump log")) {
    std::cerr << "forkliftctl: error: " << log_path << ": " << *problem << '\n';
    return 2;
  }
  std::ifstream in(log_path);
  if (!in) throw std::runtime_error("cannot read " + log_path);
  forklift::vehicle::StreamChecker checker;
  std::string line;
  std::uint64_t unparsed = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (auto frame = forklift::vehicle::parse_candump_line(line)) {
      checker.add(*frame);
    } else {
      ++unparsed;
    }
  }
  const forklift::vehicle::StreamCheck& result = checker.result();
  bool complete = true;
  for (const forklift::vehicle::MessageInfo& info : forklift::vehicle::message_catalog()) {
    const auto it = result.by_id.find(info.id);
    const forklift::vehicle::IdCheck check =
        it == result.by_id.end() ? forklift::vehicle::IdCheck{} : it->second;
    std::cout << fmt::format("0x{:03X} {:<20} frames {:6}  bad {:3}  repeated {:3}  missing {:3}\n",
                             info.id, info.name, check.frames, check.bad_crc,
                             check.repeated_counter, check.counter_jumps);
    if (info.sender == forklift::vehicle::Node::kForkliftd && check.frames == 0) complete = false;
  }
  std::cout << fmt::format("foreign frames {}, unparsed lines {}\n", result.foreign_frames,
                           unparsed);
  const bool clean = result.clean();
  std::cout << (clean && complete
                    ? "clean\n"
                    : (clean ? "incomplete: a command stream is missing\n" : "NOT clean\n"));
  return clean && complete ? 0 : 1;
}

int sim_truck(const std::string& can_url, std::uint64_t seed, double max_seconds) {
  const std::string prefix = "socketcan:";
  if (can_url.rfind(prefix, 0) != 0) {
    std::cerr << "forkliftctl: --can must be socketcan:IFACE\n";
    return 2;
  }
  auto bus = open_bus(can_url.substr(prefix.size()));
  forklift::sim::ForkliftModel model(forklift::sim::ForkliftModelParams{}, seed);
  forklift::sim::DbwGateway gateway(*bus, forklift::sim::DbwGatewayParams{}, model);
  install_signal_handlers();
  forklift::core::LoopConfig config;
  config.rate_hz = 200.0;
  forklift::core::LoopExecutor executor(config);
  (void)executor.start([&gateway](const forklift::core::Tick& tick) { gateway.step(tick.wake_s); });
  const double start = forklift::hal::MonotonicClock().now();
  while (!g_interrupted.load() &&
         (max_seconds <= 0.0 || forklift::hal::MonotonicClock().now() - start < max_seconds)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  executor.request_stop();
  executor.join();
  const forklift::sim::DbwGatewayStatus& s = gateway.status();
  std::cout << fmt::format(
      "sim truck: mode {} reason {}; activations {} timeouts {}; accepted {} commands, rejected "
      "crc {} counter {} malformed {}, lost {}, sent {} frames; travelled {:.3f} m; speed {:.3f} "
      "m/s\n",
      forklift::vehicle::to_string(s.mode), forklift::vehicle::to_string(s.reason), s.activations,
      s.timeouts, s.commands_accepted, s.rejected_bad_crc, s.rejected_repeated_counter,
      s.rejected_malformed, s.lost_frames, s.frames_sent, model.state().odometer_m,
      model.state().speed_mps);
  if (s.timeouts > 0 && std::isfinite(s.stop_started_s)) {
    double last_command = s.last_valid_s[0];
    for (double t : s.last_valid_s) last_command = std::max(last_command, t);
    std::cout << fmt::format(
        "last stop: brake {:.3f} s after the last valid command at {:.3f} m/s; stopped in "
        "{:.3f} m\n",
        s.stop_started_s - last_command, s.stop_start_speed_mps,
        model.state().odometer_m - s.stop_start_odometer_m);
  }
  return 0;
}

}  // namespace forkliftctl
