#include "hal/linux/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <linux/net_tstamp.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "hal/linux/fd_stream.hpp"

namespace forklift::hal {

namespace {

double to_seconds(const timespec& ts) {
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double clock_s(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return to_seconds(ts);
}

// CLOCK_REALTIME - CLOCK_MONOTONIC. The realtime read is bracketed by two monotonic reads and the
// tightest of three brackets wins: a preemption between the reads (common in a loaded VM or UML,
// where each read may be a syscall) would otherwise skew every stamp converted with it.
double realtime_minus_monotonic_s() {
  double best_width = 1e9;
  double best_offset = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double m1 = clock_s(CLOCK_MONOTONIC);
    const double r = clock_s(CLOCK_REALTIME);
    const double m2 = clock_s(CLOCK_MONOTONIC);
    if (m2 - m1 < best_width) {
      best_width = m2 - m1;
      best_offset = r - 0.5 * (m1 + m2);
    }
    if (best_width < 20e-6) break;
  }
  return best_offset;
}

Error errno_error(ErrorCode code, const char* what) {
  return Error{code, errno, what};
}

}  // namespace

Result<std::unique_ptr<SocketCanBus>> SocketCanBus::open(const std::string& iface,
                                                         SocketCanOptions options) {
  UniqueFd fd(::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW));
  if (!fd.valid()) {
    if (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT) {
      return errno_error(ErrorCode::kNotSupported,
                         "SocketCAN (AF_CAN / CAN_RAW) not available in this kernel");
    }
    return errno_error(ErrorCode::kIo, "socket(PF_CAN) failed");
  }
  if (iface.size() >= IFNAMSIZ)
    return Error{ErrorCode::kInvalidArgument, EINVAL, "interface name too long"};
  const unsigned index = if_nametoindex(iface.c_str());
  if (index == 0) return Error{ErrorCode::kNotFound, errno, "CAN interface not found"};

  const can_err_mask_t err_mask =
      CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED | CAN_ERR_TX_TIMEOUT;
  if (setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(CAN_RAW_ERR_FILTER) failed");
  }
  const int own = options.receive_own ? 1 : 0;
  if (setsockopt(fd.get(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(CAN_RAW_RECV_OWN_MSGS) failed");
  }
  const int stamping = SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE;
  if (setsockopt(fd.get(), SOL_SOCKET, SO_TIMESTAMPING, &stamping, sizeof stamping) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(SO_TIMESTAMPING) failed");
  }
  const int one = 1;
  if (setsockopt(fd.get(), SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(SO_RXQ_OVFL) failed");
  }
  if (options.receive_buffer_bytes > 0 &&
      setsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes,
                 sizeof options.receive_buffer_bytes) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(SO_RCVBUF) failed");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return errno_error(ErrorCode::kIo, "bind to CAN interface failed");
  }
  return std::make_unique<SocketCanBus>(std::move(fd), options);
}

Result<void> SocketCanBus::send(const CanFrame& frame) {
  if (frame.len > CAN_MAX_DLEN)
    return Error{ErrorCode::kInvalidArgument, EINVAL, "CAN frame longer than 8 bytes"};
  can_frame raw{};
  raw.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  raw.len = frame.len;
  std::memcpy(raw.data, frame.data.data(), frame.len);

  // ENOBUFS comes at once when the qdisc queue (txqueuelen) is full, even on a blocking socket,
  // and POLLOUT does not cover it (it reports socket buffer room): so wait on POLLOUT first, and
  // sleep in short steps when poll says ready but the queue is still full. Never spin.
  constexpr double kSleepStep_s = 0.0001;
  // The retry budget starts at the first refused write: the common case (the frame is queued at
  // once) then costs one system call, not two.
  double deadline = -1.0;
  bool slept_on_poll = false;
  for (;;) {
    const ssize_t n = ::write(fd_.get(), &raw, sizeof raw);
    if (n == static_cast<ssize_t>(sizeof raw)) {
      ++stats_.tx_frames;
      return ok();
    }
    if (n >= 0) {
      ++stats_.tx_dropped;
      return Error{ErrorCode::kIo, 0, "short write of a CAN frame"};
    }
    const int e = errno;
    if (e == EINTR) continue;
    if (e == ENETDOWN) {
      ++stats_.tx_dropped;
      if (stats_.bus_off) return Error{ErrorCode::kBusOff, e, "CAN controller is bus-off"};
      return Error{ErrorCode::kIo, e, "CAN interface is down"};
    }
    if (e != ENOBUFS && e != EAGAIN) {
      ++stats_.tx_dropped;
      return Error{ErrorCode::kIo, e, "CAN write failed"};
    }
    const double now = clock_s(CLOCK_MONOTONIC);
    if (deadline < 0.0) deadline = now + options_.send_retry_budget_s;
    const double remaining = deadline - now;
    if (remaining <= 0.0) {
      ++stats_.tx_dropped;
      return Error{ErrorCode::kDropped, e, "CAN transmit queue full, frame dropped"};
    }
    if (e == EAGAIN && !slept_on_poll) {
      auto ready = wait_fd(fd_.get(), POLLOUT, remaining);
      if (!ready) {
        ++stats_.tx_dropped;
        return ready.error();
      }
      slept_on_poll = true;
      continue;
    }
    const double step = std::min(remaining, kSleepStep_s);
    timespec ts{0, static_cast<long>(step * 1e9)};
    while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) {
    }
    slept_on_poll = false;
  }
}

void SocketCanBus::push_pending(const CanEvent& event) {
  if (pending_count_ == pending_.size()) return;  // cannot happen: at most 6 per message
  pending_[(pending_head_ + pending_count_) % pending_.size()] = event;
  ++pending_count_;
}

std::size_t decode_can_error_frame(std::uint32_t can_id, std::span<const std::uint8_t, 8> data,
                                   std::span<CanErrorKind, kMaxCanErrorKinds> out) {
  std::size_t n = 0;
  if ((can_id & CAN_ERR_BUSOFF) != 0U) out[n++] = CanErrorKind::kBusOff;
  if ((can_id & CAN_ERR_RESTARTED) != 0U) out[n++] = CanErrorKind::kRestarted;
  if ((can_id & CAN_ERR_TX_TIMEOUT) != 0U) out[n++] = CanErrorKind::kTxTimeout;
  if ((can_id & CAN_ERR_CRTL) != 0U) {
    // data[1] says which problem: an rx overflow in the controller loses frames, like a socket
    // overflow, so it gets the same kind.
    out[n++] = (data[1] & CAN_ERR_CRTL_RX_OVERFLOW) != 0U ? CanErrorKind::kRxOverflow
                                                          : CanErrorKind::kControllerProblem;
  }
  if (n == 0) out[n++] = CanErrorKind::kProtocol;
  return n;
}

void SocketCanBus::decode_error_frame(std::uint32_t can_id, std::span<const std::uint8_t, 8> data,
                                      double stamp_s) {
  std::array<CanErrorKind, kMaxCanErrorKinds> kinds{};
  const std::size_t n = decode_can_error_frame(can_id, data, kinds);
  for (std::size_t i = 0; i < n; ++i) {
    if (kinds[i] == CanErrorKind::kBusOff) stats_.bus_off = true;
    if (kinds[i] == CanErrorKind::kRestarted) stats_.bus_off = false;
    CanEvent ev{};
    ev.type = CanEvent::Type::kError;
    ev.error = CanErrorEvent{kinds[i], stamp_s};
    push_pending(ev);
    ++stats_.error_events;
  }
}

double SocketCanBus::clock_offset(double realtime_stamp_s, double mono_now_s) {
  // Measuring the offset takes three to nine clock reads, each a system call under UML: per
  // frame that was most of the receive path's cost. It is kept and measured again when it is
  // older than 0.1 s (an NTP slew moves it by at most 50 us in that time) or when it would put
  // the frame in the future or more than 0.1 s in the past (the clock was stepped).
  constexpr double kMaxAge = 0.1;
  const double candidate = realtime_stamp_s - offset_s_;
  if (offset_measured_ && mono_now_s - offset_at_s_ < kMaxAge && candidate <= mono_now_s &&
      candidate >= mono_now_s - kMaxAge) {
    return offset_s_;
  }
  offset_s_ = realtime_minus_monotonic_s();
  offset_at_s_ = mono_now_s;
  offset_measured_ = true;
  return offset_s_;
}

Result<std::optional<CanEvent>> SocketCanBus::receive() {
  if (pending_count_ > 0) {
    CanEvent ev = pending_[pending_head_];
    pending_head_ = (pending_head_ + 1) % pending_.size();
    --pending_count_;
    return std::optional<CanEvent>(ev);
  }
  can_frame raw{};
  iovec iov{&raw, sizeof raw};
  // Room for SCM_TIMESTAMPING (3 timespecs) and SO_RXQ_OVFL (one u32), with headers.
  alignas(cmsghdr)
      std::array<char, CMSG_SPACE(sizeof(timespec) * 3) + CMSG_SPACE(sizeof(std::uint32_t))>
          control{};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control.data();
  msg.msg_controllen = control.size();
  ssize_t n = 0;
  do {
    n = ::recvmsg(fd_.get(), &msg, MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return std::optional<CanEvent>{};
    if (errno == ENETDOWN) return Error{ErrorCode::kDisconnected, errno, "CAN interface is down"};
    return errno_error(ErrorCode::kIo, "CAN read failed");
  }
  if (n != static_cast<ssize_t>(sizeof raw))
    return Error{ErrorCode::kMalformed, 0, "short CAN frame"};

  const double mono_now = clock_s(CLOCK_MONOTONIC);
  double stamp = mono_now;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMPING) {
      std::array<timespec, 3> ts{};
      std::memcpy(ts.data(), CMSG_DATA(c), sizeof ts);
      if (ts[0].tv_sec != 0 || ts[0].tv_nsec != 0) {
        stamp = std::min(mono_now, to_seconds(ts[0]) - clock_offset(to_seconds(ts[0]), mono_now));
      }
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      // The kernel's counter is cumulative and wraps at 2^32; unsigned subtraction handles it.
      const std::uint32_t delta = drops - last_drop_count_;
      last_drop_count_ = drops;
      if (delta != 0U) {
        stats_.rx_dropped += delta;
        CanEvent ev{};
        ev.type = CanEvent::Type::kError;
        ev.error = CanErrorEvent{CanErrorKind::kRxOverflow, stamp};
        push_pending(ev);
        ++stats_.error_events;
      }
    }
  }

  if ((raw.can_id & CAN_ERR_FLAG) != 0U) {
    decode_error_frame(raw.can_id & CAN_ERR_MASK, std::span<const std::uint8_t, 8>(raw.data),
                       stamp);
  } else {
    CanEvent ev{};
    ev.type = CanEvent::Type::kFrame;
    ev.frame.extended = (raw.can_id & CAN_EFF_FLAG) != 0U;
    ev.frame.id = raw.can_id & (ev.frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    ev.frame.len = std::min<std::uint8_t>(raw.len, CAN_MAX_DLEN);
    std::memcpy(ev.frame.data.data(), raw.data, ev.frame.len);
    ev.frame.stamp_s = stamp;
    ++stats_.rx_frames;
    // A bus-off controller receives nothing: a frame proves it recovered, even when the
    // "restarted" error frame was lost to a receive overflow.
    stats_.bus_off = false;
    push_pending(ev);
  }
  return receive();
}

Result<void> SocketCanBus::set_filters(std::span<const CanFilter> filters) {
  if (filters.size() > kMaxFilters)
    return Error{ErrorCode::kInvalidArgument, EINVAL, "too many CAN filters"};
  std::array<can_filter, kMaxFilters> raw{};
  std::size_t count = filters.size();
  if (count == 0) {
    // An empty CAN_RAW_FILTER means "nothing" to the kernel; the interface means "everything".
    raw[0] = can_filter{0, 0};
    count = 1;
  }
  for (std::size_t i = 0; i < filters.size(); ++i) {
    // The flag bits stay out of the mask, so a filter matches standard and extended ids alike.
    raw[i] = can_filter{filters[i].id & CAN_EFF_MASK, filters[i].mask & CAN_EFF_MASK};
  }
  if (setsockopt(fd_.get(), SOL_CAN_RAW, CAN_RAW_FILTER, raw.data(),
                 static_cast<socklen_t>(count * sizeof(can_filter))) != 0) {
    return errno_error(ErrorCode::kIo, "setsockopt(CAN_RAW_FILTER) failed");
  }
  return ok();
}

}  // namespace forklift::hal
