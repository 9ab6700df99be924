#include "sim/sim_hokuyo_server.hpp"

#include <algorithm>
#include <array>
#include <chrono>

namespace forklift::sim {

namespace {
// Longest wall-clock wait between device steps: scans are due every 25 ms and a virtual clock
// may jump at any moment.
constexpr double kMaxWaitS = 0.001;
}  // namespace

SimHokuyoServer::SimHokuyoServer(std::unique_ptr<SimHokuyo> device, const hal::Clock& clock)
    : device_(std::move(device)), clock_(clock) {}

Result<std::unique_ptr<SimHokuyoServer>> SimHokuyoServer::listen_tcp(
    std::unique_ptr<SimHokuyo> device, const hal::Clock& clock, std::string_view host,
    std::uint16_t port) {
  auto listener = hal::TcpListener::listen(host, port);
  if (!listener) return listener.error();
  std::unique_ptr<SimHokuyoServer> server(new SimHokuyoServer(std::move(device), clock));
  server->port_ = listener->port();
  server->listener_ = std::make_unique<hal::TcpListener>(std::move(listener).value());
  server->start();
  return server;
}

Result<std::unique_ptr<SimHokuyoServer>> SimHokuyoServer::open_pty(
    std::unique_ptr<SimHokuyo> device, const hal::Clock& clock) {
  auto pty = hal::PtyPair::open();
  if (!pty) return pty.error();
  std::unique_ptr<SimHokuyoServer> server(new SimHokuyoServer(std::move(device), clock));
  server->pty_ = std::make_unique<hal::PtyPair>(std::move(pty).value());
  server->pty_path_ = server->pty_->slave_path();
  server->pty_master_ = server->pty_->take_master();
  server->start();
  return server;
}

SimHokuyoServer::~SimHokuyoServer() {
  stop();
}

void SimHokuyoServer::start() {
  thread_ = std::thread([this] { run(); });
}

void SimHokuyoServer::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void SimHokuyoServer::post(std::function<void(SimHokuyo&, double)> action) {
  std::lock_guard<std::mutex> lock(actions_mutex_);
  actions_.push_back(std::move(action));
}

SimHokuyoServerStats SimHokuyoServer::stats() const {
  return SimHokuyoServerStats{connections_.load(), bytes_in_.load(), bytes_out_.load(),
                              scans_sent_.load(), state_.load()};
}

void SimHokuyoServer::flush(hal::ByteStream& stream, double budget_s) {
  const double until = clock_.now() + budget_s;
  const auto wall_until = std::chrono::steady_clock::now() +
                          std::chrono::microseconds(static_cast<long>(budget_s * 1e6));
  while (!device_->output().empty()) {
    const std::string& out = device_->output();
    auto n = stream.write(std::span<const std::uint8_t>(
        reinterpret_cast<const std::uint8_t*>(out.data()), out.size()));
    if (!n) return;
    bytes_out_ += *n;
    device_->consume_output(*n);
    if (*n == 0) {
      if (clock_.now() > until && std::chrono::steady_clock::now() > wall_until) return;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
}

void SimHokuyoServer::serve(hal::ByteStream& stream, bool is_tcp) {
  std::array<std::uint8_t, 4096> buf{};
  for (;;) {
    auto n = stream.read(buf);
    const double now = clock_.now();
    if (!n) {
      device_->connection_closed(now);
      if (is_tcp) client_.reset();
      return;
    }
    if (*n == 0) break;
    bytes_in_ += *n;
    device_->receive(std::span<const std::uint8_t>(buf.data(), *n), now);
  }
  device_->step(clock_.now());
  flush(stream, 0.0);
  if (device_->take_disconnect_request()) {
    flush(stream, 0.05);
    device_->connection_closed(clock_.now());
    if (is_tcp) client_.reset();
  }
}

void SimHokuyoServer::run() {
  while (!stop_.load()) {
    {
      std::vector<std::function<void(SimHokuyo&, double)>> actions;
      {
        std::lock_guard<std::mutex> lock(actions_mutex_);
        actions.swap(actions_);
      }
      for (auto& action : actions) action(*device_, clock_.now());
    }
    device_->step(clock_.now());
    if (pty_master_) {
      serve(*pty_master_, false);
    } else if (client_) {
      serve(*client_, true);
    } else {
      // Nobody listening: whatever the device says is lost, as on an unplugged cable.
      device_->take_disconnect_request();
      device_->consume_output(device_->output().size());
      auto accepted = listener_->accept(0.0);
      if (accepted) {
        client_ = std::move(accepted).value();
        ++connections_;
        continue;
      }
    }
    scans_sent_.store(device_->scans_sent());
    state_.store(device_->state());
    hal::ByteStream* stream = pty_master_ ? pty_master_.get() : client_.get();
    if (stream != nullptr) {
      // With output still queued (the peer's buffer is full) poll rather than spin.
      const double wait = device_->output().empty()
                              ? std::clamp(device_->next_event_s() - clock_.now(), 0.0, kMaxWaitS)
                              : kMaxWaitS;
      (void)stream->wait_readable(wait);
    } else {
      // Waits for the next client without holding up the device's clock for long.
      auto accepted = listener_->accept(kMaxWaitS);
      if (accepted) {
        client_ = std::move(accepted).value();
        ++connections_;
      }
    }
  }
}

}  // namespace forklift::sim
