#include "app/daemon.hpp"

#include <grp.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

#include "app/command_dispatch.hpp"
#include "app/command_server.hpp"
#include "app/control_loop.hpp"
#include "app/device_factory.hpp"
#include "app/lidar_set.hpp"
#include "app/logging.hpp"
#include "app/loop_params.hpp"
#include "app/perception_stage.hpp"
#include "app/planner_worker.hpp"
#include "app/recorder.hpp"
#include "app/status_json.hpp"
#include "app/watchdog_gate.hpp"
#include "core/loop_executor.hpp"
#include "hal/clock.hpp"
#include "hal/linux/sd_notifier.hpp"

namespace forklift::app {

namespace {

// The safety devices of the configuration, as drivers over the lines and the Modbus client that
// build_devices() opened. Members are optional: what the configuration does not fit stays empty.
struct SafetyDrivers {
  std::optional<estop::EstopInput> estop;
  std::optional<estop::EnableRelay> relay;
  std::optional<estop::OutputLine> beacon;
  std::optional<estop::OutputLine> horn;
  std::optional<mast_sensor::MastSensorPoller> mast_sensor;

  SafetyDrivers(const Config& c, Devices& d, const hal::Clock& clock) {
    if (d.estop.lines != nullptr) {
      estop::EstopConfig e;
      e.line = d.estop.index;
      e.polarity = c.gpio.estop_closed_reads_low ? estop::ChainPolarity::kClosedReadsLow
                                                 : estop::ChainPolarity::kClosedReadsHigh;
      e.debounce.release_s = c.gpio.estop_release_s;
      estop.emplace(*d.estop.lines, e);
    }
    if (d.relay.lines != nullptr) {
      relay.emplace(*d.relay.lines, d.relay.index,
                    c.gpio.relay_pulsed ? estop::RelayMode::kPulsed : estop::RelayMode::kLevel);
    }
    if (d.beacon.lines != nullptr) beacon.emplace(*d.beacon.lines, d.beacon.index);
    if (d.horn.lines != nullptr) horn.emplace(*d.horn.lines, d.horn.index);
    if (d.mast_sensor) mast_sensor.emplace(*d.mast_sensor, clock, c.mast_sensor.poller);
  }

  SafetyIo io() {
    SafetyIo io;
    io.estop = estop ? &*estop : nullptr;
    io.relay = relay ? &*relay : nullptr;
    io.beacon = beacon ? &*beacon : nullptr;
    io.horn = horn ? &*horn : nullptr;
    io.mast_sensor = mast_sensor ? &*mast_sensor : nullptr;
    return io;
  }
};

// The group `name`'s id; none for "" or a group this system does not have (warned).
std::optional<gid_t> group_id(const std::string& name, const char* role) {
  if (name.empty()) return std::nullopt;
  std::vector<char> buffer(16384);
  group g{};
  group* found = nullptr;
  if (::getgrnam_r(name.c_str(), &g, buffer.data(), buffer.size(), &found) != 0 ||
      found == nullptr) {
    spdlog::warn("command_server.{} = \"{}\": no such group; nobody is in it", role, name);
    return std::nullopt;
  }
  return found->gr_gid;
}

bool in_group(gid_t gid) {
  if (::getegid() == gid || ::geteuid() == 0) return true;
  std::vector<gid_t> groups(static_cast<std::size_t>(std::max(::getgroups(0, nullptr), 0)));
  const int n = ::getgroups(static_cast<int>(groups.size()), groups.data());
  return std::find(groups.begin(), groups.begin() + std::max(n, 0), gid) != groups.end();
}

// Who may do what on the socket (CommandServerAccess) from the configuration's group names.
CommandServerAccess command_access(const CommandServerSection& c) {
  CommandServerAccess a;
  a.operator_gid = group_id(c.operator_group, "operator_group");
  a.read_only_gid = group_id(c.read_only_group, "read_only_group");
  const std::optional<gid_t> socket_group = a.read_only_gid ? a.read_only_gid : a.operator_gid;
  // Only a group the daemon is in can be given the socket (chgrp); otherwise its members could
  // not connect, and only root and the daemon's user can (a warning, not a refusal: a developer's
  // daemon on a machine that has the service's group).
  if (socket_group && in_group(*socket_group)) {
    a.socket_gid = socket_group;
  } else if (socket_group) {
    spdlog::warn("the command socket stays in the daemon's group: forkliftd is not in gid {}",
                 *socket_group);
  }
  return a;
}

// The fallback socket's own directory (/tmp/forkliftd-UID): created 0700 when missing; the
// server then checks that it is the daemon's and nobody else's.
void prepare_socket_directory(const std::string& socket_path) {
  const std::string dir = socket_path.substr(0, socket_path.rfind('/'));
  if (dir != private_socket_dir()) return;
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) {
    throw std::runtime_error("cannot create " + dir + ": " + std::strerror(errno));
  }
}

void write_stats_json(const std::string& path, const core::LoopStatsSnapshot& stats) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << loop_stats_to_json(stats).dump(2) << '\n';
  if (!out) throw std::runtime_error("writing " + path + " failed");
}

void print_stats(const core::LoopStatsSnapshot& s) {
  std::cout << fmt::format(
      "loop: {} cycles at {:.0f} us, {} overruns, {} skipped, {} loop heap allocations\n"
      "wake lateness us: p50 {:.1f} p99 {:.1f} max {:.1f} mean {:.1f}\n"
      "exec us:          p50 {:.1f} p99 {:.1f} max {:.1f} mean {:.1f}\n",
      s.cycles, s.period_us, s.overruns, s.skipped_cycles, s.loop_heap_allocations,
      s.wake_lateness_us.p50, s.wake_lateness_us.p99, s.wake_lateness_us.max,
      s.wake_lateness_us.mean, s.exec_us.p50, s.exec_us.p99, s.exec_us.max, s.exec_us.mean);
}

}  // namespace

Daemon::Daemon(Config config) : config_(std::move(config)) {}

int Daemon::run(std::optional<double> run_for_s, const std::string& stats_json_path) {
  // Signals are taken synchronously by this thread (sigtimedwait); every thread started from here
  // on inherits the blocked mask, so none is interrupted by them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGPIPE);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const hal::MonotonicClock clock;
  const double started_s = clock.now();
  Devices devices = build_devices(config_);
  core::EventLog loop_log;
  ControlLoopParams params = loop_params(config_);
  if (devices.sim) params.initial_pose = devices.sim->start_pose();
  // --record: the recorder sees every frame on the vehicle bus, every scan and every tick.
  std::unique_ptr<Recorder> recorder;
  std::unique_ptr<RecordingCanBus> recorded_bus;
  if (!config_.record.dir.empty()) {
    RecorderLimits limits;
    limits.segment_bytes = static_cast<std::uint64_t>(config_.record.segment_mb * 1048576.0);
    limits.total_bytes = static_cast<std::uint64_t>(config_.record.total_mb * 1048576.0);
    recorder = std::make_unique<Recorder>(config_.record.dir,
                                          recording_start(config_, params, "forkliftd"), limits);
    recorded_bus = std::make_unique<RecordingCanBus>(*devices.vehicle_can, *recorder, clock);
    spdlog::info("recording to {} (run {}; files of {} MB, at most {} MB of each kind)",
                 config_.record.dir, recorder->run_id(), config_.record.segment_mb,
                 config_.record.total_mb);
  }
  vehicle::VehicleLink link(recorded_bus ? static_cast<hal::CanBus&>(*recorded_bus)
                                         : *devices.vehicle_can);
  LidarSet lidars(config_, devices.sim.get());
  SafetyDrivers safety_drivers(config_, devices, clock);
  if (!config_.gpio.configured) {
    spdlog::warn(
        "no [gpio] table: forkliftd has no e-stop input and no enable relay of its own; "
        "only the truck's e-stop chain stops it");
  }
  // Perception runs on its own thread between the sensors and the loop; planning on another.
  PerceptionStage perception(lidars, scan_processor_config(params.mounts));
  PlannerWorker planner;
  ControlLoop control(link, params, loop_log, &perception, safety_drivers.io(), &planner);
  if (recorder) {
    control.record_to(recorder.get());
    perception.record_to(recorder.get());
    recorder->start();
  }

  std::vector<core::EventLog*> logs{&loop_log};
  if (devices.sim) logs.push_back(&devices.sim->log());
  LogPump pump(logs);

  core::LoopConfig loop_config;
  loop_config.rate_hz = config_.loop.rate_hz;
  loop_config.rt.realtime_priority = config_.loop.realtime_priority;
  loop_config.rt.cpu_affinity = config_.loop.cpu_affinity;
  loop_config.rt.lock_memory = config_.loop.lock_memory;
  loop_config.name = "fl-loop";  // deadlines on whole multiples of the period (phase 0)
  core::LoopExecutor executor(loop_config);

  if (devices.sim) devices.sim->start();
  lidars.start();
  perception.start();
  if (safety_drivers.mast_sensor) safety_drivers.mast_sensor->start();
  const double period_s = 1.0 / config_.loop.rate_hz;
  const core::RtReport rt = executor.start([&control, period_s](const core::Tick& tick) {
    // A cycle that woke a whole period late has overrun: the supervisor counts them.
    control.step(tick.wake_s, tick.cycle, tick.wake_s - tick.deadline_s > period_s);
  });
  // --run-for counts from here: device set-up (slow under sanitizers) is not loop time.
  const double loop_started_s = clock.now();
  spdlog::info(
      "loop at {:.0f} Hz; SCHED_FIFO {} (priority {}), affinity {}, memory locked {}, "
      "PREEMPT_RT {}",
      config_.loop.rate_hz, rt.fifo_obtained ? "obtained" : "not used", rt.priority,
      rt.affinity_obtained ? "set" : "not set", rt.memory_locked, rt.preempt_rt);
  // One log line per step: the journal gives each line its own priority, and a step that failed
  // is a warning.
  std::istringstream rt_steps(rt.detail);
  for (std::string step; std::getline(rt_steps, step);) {
    const bool failed =
        step.find("failed") != std::string::npos || step.find("refused") != std::string::npos;
    spdlog::log(failed ? spdlog::level::warn : spdlog::level::info, "real-time setup: {}", step);
  }

  const std::string socket_path = config_.command_server.socket == "auto"
                                      ? default_socket_path(SocketSide::kServer)
                                      : config_.command_server.socket;
  if (config_.command_server.socket == "auto") prepare_socket_directory(socket_path);
  const CommandServerAccess access = command_access(config_.command_server);
  const StatusContext context{config_, devices, lidars, rt, started_s};
  // The handler runs on the server's thread, which may answer before the constructor returns.
  std::atomic<const CommandServer*> server_view{nullptr};
  CommandServer server(
      socket_path, config_.command_server.mode,
      [&](const nlohmann::json& request) -> nlohmann::json {
        const std::string cmd = request["cmd"].get<std::string>();
        if (cmd == "status") {
          nlohmann::json status = status_to_json(context, control.read_status(), executor.stats());
          if (const CommandServer* self = server_view.load()) {
            status["command_server"] = {{"requests_served", self->requests_served()},
                                        {"slow_clients_closed", self->slow_clients_closed()},
                                        {"idle_clients_closed", self->idle_clients_closed()},
                                        {"clients_refused", self->clients_refused()},
                                        {"accept_failures", self->accept_failures()},
                                        {"requests_denied", self->requests_denied()}};
          }
          if (recorder) status["recording"] = recorder_status_json(*recorder);
          return {{"ok", true}, {"status", std::move(status)}};
        }
        if (std::optional<nlohmann::json> reply =
                dispatch_control_request(request, control, config_.bench)) {
          return *std::move(reply);
        }
        if (cmd == "sim_fault") {
          if (!devices.sim) {
            return {{"ok", false}, {"error", "no simulated devices configured"}};
          }
          return devices.sim->apply_fault(request);
        }
        return {{"ok", false}, {"error", "unknown command '" + cmd + "'"}};
      },
      CommandServerLimits{}, access);
  server_view.store(&server);
  spdlog::info("forkliftd {} serving on {}", config_.path, server.path());

  hal::SdNotifier notifier;
  WatchdogGate watchdog(notifier.watchdog_interval_s());
  bool ready_sent = false;
  bool stopping = false;
  int exit_code = 0;

  for (;;) {
    timespec wait{0, 20'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &wait);
    const double now = clock.now();
    if ((sig == SIGINT || sig == SIGTERM) && !stopping) {
      spdlog::info("signal {}: stopping the truck", sig);
      stopping = true;
      notifier.stopping();
      control.request_shutdown();
    }
    if (run_for_s && now - loop_started_s >= *run_for_s && !stopping) {
      spdlog::info("--run-for {:.1f} s elapsed: stopping the truck", *run_for_s);
      stopping = true;
      notifier.stopping();
      control.request_shutdown();
    }
    const std::uint64_t heartbeat = executor.heartbeat();
    if (!ready_sent && heartbeat >= 10) {
      notifier.ready();
      notifier.status("running");
      ready_sent = true;
    }
    if (watchdog.should_ping(now, heartbeat)) notifier.watchdog();
    if (control.stopped()) break;
    if (!executor.running()) {
      spdlog::error("the loop thread ended unexpectedly");
      exit_code = 1;
      break;
    }
  }
  executor.request_stop();
  executor.join();
  if (safety_drivers.mast_sensor) safety_drivers.mast_sensor->stop();
  perception.stop();
  lidars.stop();
  if (devices.sim) devices.sim->stop();
  if (recorder) {
    recorder->stop();
    const RecorderStats r = recorder->stats();
    spdlog::log(r.dropped > 0 || r.write_errors > 0 ? spdlog::level::warn : spdlog::level::info,
                "recording in {}: {} ticks, {} scans, {} CAN frames, {} bytes; {} records dropped "
                "(a full ring), {} writes refused",
                recorder->dir(), r.cycles, r.scans, r.can_frames, r.bytes, r.dropped,
                r.write_errors);
  }

  const core::LoopStatsSnapshot stats = executor.final_stats();
  print_stats(stats);
  if (!stats_json_path.empty()) write_stats_json(stats_json_path, stats);
  spdlog::info("forkliftd stopped cleanly");
  return exit_code;
}

}  // namespace forklift::app
