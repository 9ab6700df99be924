#pragma once
// A CAN bus endpoint: classic CAN frames plus controller error events. Implemented by SocketCAN
// (hal/linux) and the in-process fake bus (hal/fake). Non-blocking on both directions.
#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "hal/result.hpp"

namespace forklift::hal {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit, or 29-bit when extended
  bool extended = false;
  std::uint8_t len = 0;  // 0..8
  std::array<std::uint8_t, 8> data{};
  double stamp_s = 0.0;  // receive time, host monotonic seconds (0 for frames to send)
};

enum class CanErrorKind : std::uint8_t {
  kBusOff,
  kControllerProblem,  // error passive / warning / overflow reported by the controller
  kRestarted,          // controller recovered from bus-off
  kTxTimeout,
  kRxOverflow,         // frames lost before the application read them
  kProtocol,
};

const char* to_string(CanErrorKind kind);

struct CanErrorEvent {
  CanErrorKind kind = CanErrorKind::kProtocol;
  double stamp_s = 0.0;
};

// What receive() hands back: a frame, or an error event.
struct CanEvent {
  enum class Type : std::uint8_t { kFrame, kError } type = Type::kFrame;
  CanFrame frame{};
  CanErrorEvent error{};
};

struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  // a frame passes when (frame.id & mask) == (id & mask)
};

struct CanBusStats {
  std::uint64_t tx_frames = 0;
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_dropped = 0;  // gave up after the bounded retry (queue full) or bus-off
  std::uint64_t rx_dropped = 0;  // lost before read (socket overflow / fake ring full)
  std::uint64_t error_events = 0;
  bool bus_off = false;
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  // Queues one frame. Never blocks for long: a full queue is retried within a small bound, then the
  // frame is dropped and counted (kDropped).
  virtual Result<void> send(const CanFrame& frame) = 0;
  // Next frame or error event, if any (std::nullopt = nothing now).
  virtual Result<std::optional<CanEvent>> receive() = 0;
  // Replaces the receive filters; an empty span receives everything.
  virtual Result<void> set_filters(std::span<const CanFilter> filters) = 0;
  [[nodiscard]] virtual CanBusStats stats() const = 0;
};

}  // namespace forklift::hal
