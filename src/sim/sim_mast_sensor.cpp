#include "sim/sim_mast_sensor.hpp"

#include <modbus/modbus.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <optional>

#include "hal/linux/fd_stream.hpp"

namespace forklift::sim {

namespace {

constexpr std::uint32_t kIndicationTimeoutUs = 50'000;  // how often the thread checks stop()

struct ModbusFree {
  void operator()(modbus_t* ctx) const { modbus_free(ctx); }
};
struct MappingFree {
  void operator()(modbus_mapping_t* m) const { modbus_mapping_free(m); }
};
using ModbusPtr = std::unique_ptr<modbus_t, ModbusFree>;
using MappingPtr = std::unique_ptr<modbus_mapping_t, MappingFree>;

}  // namespace

// Neither context is ever modbus_connect()ed or modbus_close()d: the descriptors they use belong
// to the members below, which close them.
struct SimMastSensorServer::Parts {
  SimMastSensorConfig config;
  MastValuesSource source;
  MappingPtr mapping;
  ModbusPtr ctx;        // receives requests (and replies, on TCP)
  ModbusPtr reply_ctx;  // RTU: builds replies into reply_out
  std::optional<hal::TcpListener> listener;
  std::unique_ptr<hal::TcpStream> client;
  std::optional<hal::PtyPair> pty;
  std::unique_ptr<hal::ByteStream> master;
  hal::UniqueFd reply_out;  // reply_ctx writes here
  hal::UniqueFd reply_in;   // the server reads the reply from here
};

SimMastSensorServer::SimMastSensorServer(std::unique_ptr<Parts> parts) : parts_(std::move(parts)) {}

namespace {

Result<std::unique_ptr<SimMastSensorServer::Parts>> make_parts(const SimMastSensorConfig& config,
                                                               MastValuesSource source) {
  if (auto r = mast_sensor::validate(config.map, config.calibration); !r) return r.error();
  auto parts = std::make_unique<SimMastSensorServer::Parts>();
  parts->config = config;
  parts->source = std::move(source);
  const unsigned first = config.map.first;
  const unsigned count = config.map.count;
  parts->mapping.reset(modbus_mapping_new_start_address(0, 0, 0, 0, first, count, first, count));
  if (!parts->mapping) return Error{ErrorCode::kIo, errno, "modbus_mapping_new failed"};
  return parts;
}

}  // namespace

Result<std::unique_ptr<SimMastSensorServer>> SimMastSensorServer::listen_tcp(
    const SimMastSensorConfig& config, MastValuesSource source, std::string_view host,
    std::uint16_t port) {
  auto parts = make_parts(config, std::move(source));
  if (!parts) return parts.error();
  auto listener = hal::TcpListener::listen(host, port, 4);
  if (!listener) return listener.error();
  (*parts)->listener.emplace(std::move(listener).value());
  (*parts)->ctx.reset(modbus_new_tcp("127.0.0.1", 0));
  if (!(*parts)->ctx) return Error{ErrorCode::kIo, errno, "modbus_new_tcp failed"};
  modbus_set_indication_timeout((*parts)->ctx.get(), 0, kIndicationTimeoutUs);
  const std::uint16_t bound = (*parts)->listener->port();
  auto server = std::make_unique<SimMastSensorServer>(std::move(parts).value());
  server->port_ = bound;
  server->running_ = true;
  server->thread_ = std::thread([s = server.get()] { s->run_tcp(); });
  return server;
}

Result<std::unique_ptr<SimMastSensorServer>> SimMastSensorServer::open_rtu_pty(
    const SimMastSensorConfig& config, MastValuesSource source) {
  auto parts = make_parts(config, std::move(source));
  if (!parts) return parts.error();
  Parts& p = **parts;
  auto pty = hal::PtyPair::open();
  if (!pty) return pty.error();
  p.pty.emplace(std::move(pty).value());
  p.master = p.pty->take_master();
  const int master_fd = dynamic_cast<hal::FdStream&>(*p.master).fd();
  std::array<int, 2> pair{-1, -1};
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pair.data()) != 0) {
    return Error{ErrorCode::kIo, errno, "socketpair failed"};
  }
  p.reply_in.reset(pair[0]);
  p.reply_out.reset(pair[1]);
  // The device name is never opened (see the header).
  p.ctx.reset(modbus_new_rtu("/dev/null", 19200, 'N', 8, 1));
  p.reply_ctx.reset(modbus_new_rtu("/dev/null", 19200, 'N', 8, 1));
  if (!p.ctx || !p.reply_ctx) return Error{ErrorCode::kIo, errno, "modbus_new_rtu failed"};
  modbus_set_slave(p.ctx.get(), config.unit);
  modbus_set_slave(p.reply_ctx.get(), config.unit);
  modbus_set_socket(p.ctx.get(), master_fd);
  modbus_set_socket(p.reply_ctx.get(), p.reply_out.get());
  modbus_set_indication_timeout(p.ctx.get(), 0, kIndicationTimeoutUs);
  std::string path = p.pty->slave_path();
  auto server = std::make_unique<SimMastSensorServer>(std::move(parts).value());
  server->pty_path_ = std::move(path);
  server->running_ = true;
  server->thread_ = std::thread([s = server.get()] { s->run_rtu(); });
  return server;
}

SimMastSensorServer::~SimMastSensorServer() {
  stop();
}

void SimMastSensorServer::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

Result<void> SimMastSensorServer::set_fault(MastSensorFault fault, std::uint8_t exception_code) {
  if (fault == MastSensorFault::kCorruptCrc && !parts_->reply_ctx) {
    return Error{ErrorCode::kNotSupported, 0, "Modbus TCP has no CRC to corrupt"};
  }
  exception_code_ = exception_code;
  fault_ = fault;
  return ok();
}

SimMastSensorStats SimMastSensorServer::stats() const {
  SimMastSensorStats s;
  s.requests = stats_.requests.load();
  s.replies = stats_.replies.load();
  s.exceptions = stats_.exceptions.load();
  s.corrupted = stats_.corrupted.load();
  s.ignored = stats_.ignored.load();
  s.connections = stats_.connections.load();
  return s;
}

void SimMastSensorServer::fill_registers() {
  const mast_sensor::MastValues values =
      parts_->source ? parts_->source() : mast_sensor::MastValues{};
  const std::size_t count = parts_->config.map.count;
  encode_mast_registers(values, parts_->config.map, parts_->config.calibration,
                        std::span<std::uint16_t>(parts_->mapping->tab_registers, count));
  encode_mast_registers(values, parts_->config.map, parts_->config.calibration,
                        std::span<std::uint16_t>(parts_->mapping->tab_input_registers, count));
}

bool SimMastSensorServer::answer(const std::uint8_t* request, int length) {
  ++stats_.requests;
  const MastSensorFault fault = fault_.load();
  if (fault == MastSensorFault::kSilent) {
    ++stats_.ignored;
    return true;
  }
  modbus_t* out = parts_->reply_ctx ? parts_->reply_ctx.get() : parts_->ctx.get();
  int rc = 0;
  if (fault == MastSensorFault::kException) {
    rc = modbus_reply_exception(out, request, exception_code_.load());
    ++stats_.exceptions;
  } else {
    fill_registers();
    rc = modbus_reply(out, request, length, parts_->mapping.get());
    ++stats_.replies;
  }
  if (rc < 0) return false;
  if (!parts_->reply_ctx) return true;
  // RTU: forward the reply libmodbus just wrote into the socketpair to the line.
  std::array<std::uint8_t, MODBUS_RTU_MAX_ADU_LENGTH> reply{};
  const ssize_t n = ::recv(parts_->reply_in.get(), reply.data(), reply.size(), MSG_DONTWAIT);
  if (n <= 0) return true;  // a broadcast: nothing to send
  if (fault == MastSensorFault::kCorruptCrc) {
    reply[static_cast<std::size_t>(n) - 1] ^= 0x01;
    ++stats_.corrupted;
  }
  std::size_t sent = 0;
  // The pty buffer holds kilobytes and a reply is at most 256 bytes: a short write is rare and a
  // few retries are plenty.
  for (int tries = 0; sent < static_cast<std::size_t>(n) && tries < 100; ++tries) {
    auto w = parts_->master->write(
        std::span<const std::uint8_t>(reply.data() + sent, static_cast<std::size_t>(n) - sent));
    if (!w) return false;
    sent += *w;
    if (sent < static_cast<std::size_t>(n))
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

void SimMastSensorServer::run_rtu() {
  std::array<std::uint8_t, MODBUS_RTU_MAX_ADU_LENGTH> request{};
  while (running_.load()) {
    const int rc = modbus_receive(parts_->ctx.get(), request.data());
    if (rc > 0) {
      (void)answer(request.data(), rc);
    } else if (rc < 0 && errno != ETIMEDOUT) {
      // A request with a bad CRC or a framing error: drop what is on the line and listen again.
      modbus_flush(parts_->ctx.get());
    }
  }
}

void SimMastSensorServer::run_tcp() {
  std::array<std::uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> request{};
  while (running_.load()) {
    if (!parts_->client) {
      auto accepted = parts_->listener->accept(0.05);
      if (!accepted) continue;
      parts_->client = std::move(accepted).value();
      modbus_set_socket(parts_->ctx.get(), parts_->client->fd());
      ++stats_.connections;
    }
    const int rc = modbus_receive(parts_->ctx.get(), request.data());
    if (rc > 0) {
      if (!answer(request.data(), rc)) parts_->client.reset();
    } else if (rc < 0 && errno != ETIMEDOUT) {
      parts_->client.reset();  // the client went away
      modbus_set_socket(parts_->ctx.get(), -1);
    }
  }
}

}  // namespace forklift::sim
