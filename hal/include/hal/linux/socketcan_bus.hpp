#pragma once
// A CAN_RAW socket bound to one interface (can0, vcan0). Thin: one syscall per frame on the usual
// path, no allocation after open(), suitable for the loop thread.
//
// Receive time stamps: the kernel stamps each frame (SO_TIMESTAMPING, software receive stamp,
// CLOCK_REALTIME). receive() converts it to host monotonic seconds by subtracting the realtime -
// monotonic offset sampled in the same call (bracketed reads, see the .cpp); the result is clamped
// to "now" so a realtime step between the kernel stamp and our read can never put a frame in the
// future. Frames without a stamp get the monotonic time of the read.
//
// Receive overflow: the kernel counts frames it dropped because the socket buffer was full
// (SO_RXQ_OVFL) and reports the count with the next frame queued after the drops; receive() then
// adds the difference to stats().rx_dropped and hands out a kRxOverflow event before that frame.
//
// Error frames: the socket subscribes to bus-off, controller problems, restarts and tx timeouts.
// Bus errors are left out on purpose: a broken bus floods them at the bit rate.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "hal/can_bus.hpp"
#include "hal/linux/unique_fd.hpp"

namespace forklift::hal {

struct SocketCanOptions {
  // Total time send() may spend waiting for room in a full transmit queue before it drops the
  // frame (kDropped). Small: send() runs on the loop thread.
  double send_retry_budget_s = 0.0005;
  // Socket receive buffer in bytes; 0 keeps the kernel default. Each queued frame costs far more
  // than its 16 bytes (the whole skb is accounted).
  int receive_buffer_bytes = 0;
  // Receive our own transmitted frames back (CAN_RAW_RECV_OWN_MSGS); off, as on a real bus.
  bool receive_own = false;
};

inline constexpr std::size_t kMaxCanErrorKinds = 4;

// The conditions a SocketCAN error frame reports (can_id as read, CAN_ERR_FLAG set or not; data =
// its payload), in the order bus-off, restarted, tx timeout, controller problem (kRxOverflow when
// the controller says it lost received frames); kProtocol when none of these bits is set.
// Returns how many were written to `out` (1..kMaxCanErrorKinds). Pure.
std::size_t decode_can_error_frame(std::uint32_t can_id, std::span<const std::uint8_t, 8> data,
                                   std::span<CanErrorKind, kMaxCanErrorKinds> out);

class SocketCanBus final : public CanBus {
 public:
  static constexpr std::size_t kMaxFilters = 32;

  // kNotSupported (errno EAFNOSUPPORT / EPROTONOSUPPORT) when the kernel has no CAN;
  // kNotFound (errno ENODEV) when the interface does not exist.
  static Result<std::unique_ptr<SocketCanBus>> open(const std::string& iface,
                                                    SocketCanOptions options = {});

  Result<void> send(const CanFrame& frame) override;
  Result<std::optional<CanEvent>> receive() override;
  // At most kMaxFilters (kInvalidArgument beyond). Error frames are not affected by filters.
  Result<void> set_filters(std::span<const CanFilter> filters) override;
  [[nodiscard]] CanBusStats stats() const override { return stats_; }

  [[nodiscard]] int fd() const { return fd_.get(); }

  SocketCanBus(UniqueFd fd, SocketCanOptions options) : fd_(std::move(fd)), options_(options) {}

 private:
  void push_pending(const CanEvent& event);
  // CLOCK_REALTIME - CLOCK_MONOTONIC for converting a kernel receive stamp taken at
  // `realtime_stamp_s`, measured again only when needed (see the definition).
  double clock_offset(double realtime_stamp_s, double mono_now_s);
  void decode_error_frame(std::uint32_t can_id, std::span<const std::uint8_t, 8> data,
                          double stamp_s);

  UniqueFd fd_;
  SocketCanOptions options_;
  CanBusStats stats_{};
  std::uint32_t last_drop_count_ = 0;
  // Events decoded but not yet handed out: one error frame may carry several conditions, and an
  // overflow report comes in the same message as a frame. Fixed size, no allocation.
  std::array<CanEvent, 8> pending_{};
  double offset_s_ = 0.0;
  double offset_at_s_ = 0.0;
  bool offset_measured_ = false;
  std::size_t pending_head_ = 0;
  std::size_t pending_count_ = 0;
};

}  // namespace forklift::hal
