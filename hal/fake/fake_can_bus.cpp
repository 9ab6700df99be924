#include "hal/fake/fake_can_bus.hpp"

#include <algorithm>
#include <array>
#include <random>
#include <string>

#include "hal/utility/spsc_ring.hpp"

namespace forklift::hal {

namespace {

struct Delivery {
  CanFrame frame{};
  double visible_at_s = 0.0;
  std::uint64_t seq = 0;  // bus-wide send order, breaks ties between equal delivery times
};

using Ring = hal::SpscRing<Delivery, FakeCanBus::kRingCapacity>;

// Independent events: lost if either the bus or the endpoint loses it.
double combine(double a, double b) {
  return 1.0 - (1.0 - std::clamp(a, 0.0, 1.0)) * (1.0 - std::clamp(b, 0.0, 1.0));
}

}  // namespace

class FakeCanBus::Endpoint final : public CanBus {
 public:
  Endpoint(FakeCanBus& bus, std::size_t index, std::size_t count)
      : bus_(bus), index_(index), rng_(bus.options_.seed * 0x9E3779B97F4A7C15ULL + index + 1) {
    for (std::size_t s = 0; s < count; ++s) {
      incoming_[s] = s == index ? nullptr : std::make_unique<Ring>();
    }
  }

  Result<void> send(const CanFrame& frame) override {
    if (frame.len > 8) return invalid_argument("CAN frame longer than 8 bytes");
    if (bus_off_.load(std::memory_order_acquire)) {
      tx_dropped_.fetch_add(1, std::memory_order_relaxed);
      return Error{ErrorCode::kBusOff, 0, "CAN controller is bus-off"};
    }
    const Faults& bus = bus_.bus_faults_;
    CanFrame out = frame;
    out.stamp_s = 0.0;
    if (faults_.stuck.load(std::memory_order_relaxed) ||
        bus.stuck.load(std::memory_order_relaxed)) {
      if (have_last_) {
        out = last_sent_;
        repeated_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    last_sent_ = out;
    have_last_ = true;
    tx_frames_.fetch_add(1, std::memory_order_relaxed);

    const double drop_p = combine(faults_.drop_probability.load(std::memory_order_relaxed),
                                  bus.drop_probability.load(std::memory_order_relaxed));
    if (drop_p > 0.0 && uniform_(rng_) < drop_p) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return ok();
    }
    const double corrupt_p = combine(faults_.corrupt_probability.load(std::memory_order_relaxed),
                                     bus.corrupt_probability.load(std::memory_order_relaxed));
    if (corrupt_p > 0.0 && out.len > 0 && uniform_(rng_) < corrupt_p) {
      const auto byte = static_cast<std::size_t>(rng_() % out.len);
      const auto flip = static_cast<std::uint8_t>(1 + rng_() % 255);  // never 0: the byte changes
      out.data[byte] = static_cast<std::uint8_t>(out.data[byte] ^ flip);
      corrupted_.fetch_add(1, std::memory_order_relaxed);
    }
    const double delay = std::max(0.0, faults_.delay_s.load(std::memory_order_relaxed) +
                                           bus.delay_s.load(std::memory_order_relaxed));
    Delivery d{out, bus_.clock_.now() + delay,
               bus_.next_seq_.fetch_add(1, std::memory_order_relaxed)};
    for (const auto& receiver : bus_.endpoints_) {
      if (receiver.get() == this) continue;
      // A bus-off controller takes no part in the bus; a full ring counts as the receiver's drop.
      if (receiver->bus_off_.load(std::memory_order_acquire)) continue;
      (void)receiver->incoming_[index_]->try_push(d);
    }
    return ok();
  }

  Result<std::optional<CanEvent>> receive() override {
    const bool bus_off = bus_off_.load(std::memory_order_acquire);
    if (bus_off != bus_off_seen_) {
      bus_off_seen_ = bus_off;
      return error_event(bus_off ? CanErrorKind::kBusOff : CanErrorKind::kRestarted);
    }
    for (std::size_t k = 0; k < injected_.size(); ++k) {
      std::uint32_t pending = injected_[k].load(std::memory_order_acquire);
      while (pending > 0 &&
             !injected_[k].compare_exchange_weak(pending, pending - 1, std::memory_order_acq_rel)) {
      }
      if (pending > 0) return error_event(kInjectable[k]);
    }
    const std::uint64_t drops = rx_dropped();
    if (drops != drops_seen_) {
      drops_seen_ = drops;
      return error_event(CanErrorKind::kRxOverflow);
    }
    if (bus_off) return std::optional<CanEvent>{};

    const double now = bus_.clock_.now();
    Ring* best = nullptr;
    const Delivery* best_d = nullptr;
    for (const auto& ring : incoming_) {
      if (!ring) continue;
      const Delivery* d = ring->front();
      while (d != nullptr && !passes(d->frame)) {
        Delivery discard;
        (void)ring->try_pop(discard);
        d = ring->front();
      }
      if (d == nullptr || d->visible_at_s > now) continue;
      if (best_d == nullptr || d->visible_at_s < best_d->visible_at_s ||
          (d->visible_at_s == best_d->visible_at_s && d->seq < best_d->seq)) {
        best = ring.get();
        best_d = d;
      }
    }
    if (best == nullptr) return std::optional<CanEvent>{};
    Delivery d;
    (void)best->try_pop(d);
    CanEvent ev{};
    ev.type = CanEvent::Type::kFrame;
    ev.frame = d.frame;
    ev.frame.stamp_s = d.visible_at_s;
    rx_frames_.fetch_add(1, std::memory_order_relaxed);
    return std::optional<CanEvent>(ev);
  }

  Result<void> set_filters(std::span<const CanFilter> filters) override {
    if (filters.size() > kMaxFilters) return invalid_argument("too many CAN filters");
    std::copy(filters.begin(), filters.end(), filters_.begin());
    filter_count_ = filters.size();
    return ok();
  }

  [[nodiscard]] CanBusStats stats() const override {
    CanBusStats s;
    s.tx_frames = tx_frames_.load(std::memory_order_relaxed);
    s.rx_frames = rx_frames_.load(std::memory_order_relaxed);
    s.tx_dropped = tx_dropped_.load(std::memory_order_relaxed);
    s.rx_dropped = rx_dropped();
    s.error_events = error_events_.load(std::memory_order_relaxed);
    s.bus_off = bus_off_.load(std::memory_order_relaxed);
    return s;
  }

  [[nodiscard]] FakeCanFaultCounters fault_counters() const {
    return {dropped_.load(std::memory_order_relaxed), corrupted_.load(std::memory_order_relaxed),
            repeated_.load(std::memory_order_relaxed)};
  }

  // The error kinds inject_error() can deliver, and how many of each are waiting.
  static constexpr std::array<CanErrorKind, 3> kInjectable = {
      CanErrorKind::kControllerProblem, CanErrorKind::kTxTimeout, CanErrorKind::kProtocol};
  std::array<std::atomic<std::uint32_t>, kInjectable.size()> injected_{};

  Faults faults_;
  std::atomic<bool> bus_off_{false};
  std::string name_;

 private:
  [[nodiscard]] std::uint64_t rx_dropped() const {
    std::uint64_t total = 0;
    for (const auto& ring : incoming_) {
      if (ring) total += ring->dropped();
    }
    return total;
  }

  [[nodiscard]] bool passes(const CanFrame& f) const {
    if (filter_count_ == 0) return true;
    for (std::size_t i = 0; i < filter_count_; ++i) {
      if ((f.id & filters_[i].mask) == (filters_[i].id & filters_[i].mask)) return true;
    }
    return false;
  }

  Result<std::optional<CanEvent>> error_event(CanErrorKind kind) {
    error_events_.fetch_add(1, std::memory_order_relaxed);
    CanEvent ev{};
    ev.type = CanEvent::Type::kError;
    ev.error = CanErrorEvent{kind, bus_.clock_.now()};
    return std::optional<CanEvent>(ev);
  }

  FakeCanBus& bus_;
  std::size_t index_;
  // Sender-thread state.
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  CanFrame last_sent_{};
  bool have_last_ = false;
  // Receiver-thread state.
  std::array<std::unique_ptr<Ring>, kMaxEndpoints> incoming_{};  // [sender]
  std::array<CanFilter, kMaxFilters> filters_{};
  std::size_t filter_count_ = 0;
  bool bus_off_seen_ = false;
  std::uint64_t drops_seen_ = 0;
  // Read from any thread.
  std::atomic<std::uint64_t> tx_frames_{0}, rx_frames_{0}, tx_dropped_{0}, error_events_{0};
  std::atomic<std::uint64_t> dropped_{0}, corrupted_{0}, repeated_{0};
};

namespace {

// Forwards to an endpoint the bus owns, so handing out a unique_ptr does not hand out the bus.
class EndpointHandle final : public CanBus {
 public:
  explicit EndpointHandle(CanBus& endpoint) : endpoint_(endpoint) {}
  Result<void> send(const CanFrame& frame) override { return endpoint_.send(frame); }
  Result<std::optional<CanEvent>> receive() override { return endpoint_.receive(); }
  Result<void> set_filters(std::span<const CanFilter> filters) override {
    return endpoint_.set_filters(filters);
  }
  [[nodiscard]] CanBusStats stats() const override { return endpoint_.stats(); }

 private:
  CanBus& endpoint_;
};

}  // namespace

FakeCanBus::FakeCanBus(const Clock& clock, FakeCanBusOptions options)
    : clock_(clock), options_(options) {
  const std::size_t n = std::clamp<std::size_t>(options.max_endpoints, 2, kMaxEndpoints);
  options_.max_endpoints = n;
  endpoints_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) endpoints_.push_back(std::make_unique<Endpoint>(*this, i, n));
}

FakeCanBus::~FakeCanBus() = default;

std::unique_ptr<CanBus> FakeCanBus::connect(std::string_view name) {
  const std::size_t i = claimed_.fetch_add(1, std::memory_order_relaxed);
  if (i >= endpoints_.size()) {
    claimed_.store(endpoints_.size(), std::memory_order_relaxed);
    return nullptr;
  }
  endpoints_[i]->name_ = std::string(name);
  return std::make_unique<EndpointHandle>(*endpoints_[i]);
}

CanBus& FakeCanBus::endpoint(std::size_t i) {
  return *endpoints_.at(i);
}

std::optional<std::size_t> FakeCanBus::index_of(std::string_view name) const {
  const std::size_t claimed = std::min(claimed_.load(std::memory_order_relaxed), endpoints_.size());
  for (std::size_t i = 0; i < claimed; ++i) {
    if (endpoints_[i]->name_ == name) return i;
  }
  return std::nullopt;
}

template <typename F>
void FakeCanBus::for_targets(std::size_t endpoint, F&& apply) {
  if (endpoint == kBusWide) {
    apply(bus_faults_);
  } else if (endpoint < endpoints_.size()) {
    apply(endpoints_[endpoint]->faults_);
  }
}

void FakeCanBus::set_drop_probability(std::size_t endpoint, double probability) {
  for_targets(endpoint, [&](Faults& f) { f.drop_probability.store(probability); });
}

void FakeCanBus::set_delay(std::size_t endpoint, double delay_s) {
  for_targets(endpoint, [&](Faults& f) { f.delay_s.store(delay_s); });
}

void FakeCanBus::set_corrupt_probability(std::size_t endpoint, double probability) {
  for_targets(endpoint, [&](Faults& f) { f.corrupt_probability.store(probability); });
}

void FakeCanBus::set_stuck(std::size_t endpoint, bool stuck) {
  for_targets(endpoint, [&](Faults& f) { f.stuck.store(stuck); });
}

void FakeCanBus::set_bus_off(std::size_t endpoint, bool bus_off) {
  for (std::size_t i = 0; i < endpoints_.size(); ++i) {
    if (endpoint == kBusWide || endpoint == i)
      endpoints_[i]->bus_off_.store(bus_off, std::memory_order_release);
  }
}

void FakeCanBus::inject_error(std::size_t endpoint, CanErrorKind kind) {
  for (std::size_t k = 0; k < Endpoint::kInjectable.size(); ++k) {
    if (Endpoint::kInjectable[k] != kind) continue;
    for (std::size_t i = 0; i < endpoints_.size(); ++i) {
      if (endpoint == kBusWide || endpoint == i) {
        endpoints_[i]->injected_[k].fetch_add(1, std::memory_order_acq_rel);
      }
    }
  }
}

void FakeCanBus::clear_faults() {
  for_targets(kBusWide, [](Faults& f) {
    f.drop_probability.store(0.0);
    f.delay_s.store(0.0);
    f.corrupt_probability.store(0.0);
    f.stuck.store(false);
  });
  for (std::size_t i = 0; i < endpoints_.size(); ++i) {
    set_drop_probability(i, 0.0);
    set_delay(i, 0.0);
    set_corrupt_probability(i, 0.0);
    set_stuck(i, false);
  }
  set_bus_off(kBusWide, false);
}

FakeCanFaultCounters FakeCanBus::fault_counters(std::size_t endpoint) const {
  if (endpoint >= endpoints_.size()) return {};
  return endpoints_[endpoint]->fault_counters();
}

}  // namespace forklift::hal
