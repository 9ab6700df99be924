#include "hal/fake/stream_pair.hpp"

#include <chrono>
#include <thread>

namespace forklift::hal {

namespace {

std::size_t index_of(StreamPair::Direction dir) {
  return dir == StreamPair::Direction::kAtoB ? 0 : 1;
}

// Takes up to `want` from a counter another thread may raise at any time.
std::size_t take(std::atomic<std::size_t>& counter, std::size_t want) {
  std::size_t have = counter.load(std::memory_order_acquire);
  while (have > 0) {
    const std::size_t n = std::min(have, want);
    if (counter.compare_exchange_weak(have, have - n, std::memory_order_acq_rel)) return n;
  }
  return 0;
}

class PairEnd final : public ByteStream {
 public:
  PairEnd(std::shared_ptr<StreamPair::Shared> shared, std::size_t side)
      : shared_(std::move(shared)), side_(side) {}
  ~PairEnd() override { close(); }

  Result<std::size_t> read(std::span<std::uint8_t> buf) override {
    if (self_closed()) return Error{ErrorCode::kDisconnected, 0, "stream is closed"};
    // Read the peer's state before the ring: bytes written before it closed are then visible.
    const bool gone = peer_gone();
    StreamPair::Channel& in = inbound();
    if (in.stalled.load(std::memory_order_acquire)) return std::size_t{0};
    std::size_t n = 0;
    while (n < buf.size() && in.ring.try_pop(buf[n])) ++n;
    if (n == 0 && gone && !buf.empty())
      return Error{ErrorCode::kDisconnected, 0, "peer closed the stream"};
    return n;
  }

  Result<std::size_t> write(std::span<const std::uint8_t> bytes) override {
    if (self_closed()) return Error{ErrorCode::kDisconnected, 0, "stream is closed"};
    if (peer_gone()) return Error{ErrorCode::kDisconnected, 0, "peer closed the stream"};
    StreamPair::Channel& out = outbound();
    std::size_t n = take(out.drop_next, bytes.size());  // lost on the way, but "sent"
    while (n < bytes.size()) {
      std::uint8_t byte = bytes[n];
      if (take(out.corrupt_next, 1) == 1) byte = static_cast<std::uint8_t>(~byte);
      if (!out.ring.try_push(byte)) {
        // The corruption belongs to the next byte that actually goes out.
        if (byte != bytes[n]) out.corrupt_next.fetch_add(1, std::memory_order_acq_rel);
        break;
      }
      ++n;
    }
    return n;
  }

  Result<bool> wait_readable(double timeout_s) override {
    using clock = std::chrono::steady_clock;
    const auto deadline = clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      if (self_closed()) return Error{ErrorCode::kDisconnected, 0, "stream is closed"};
      const StreamPair::Channel& in = inbound();
      if (!in.stalled.load(std::memory_order_acquire) && (!in.ring.empty() || peer_gone()))
        return true;
      if (clock::now() >= deadline) return false;
      // No fd to poll: check at a fine grain. Only callers off the loop thread wait.
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }

  [[nodiscard]] bool is_open() const override { return !self_closed(); }
  void close() override { shared_->closed[side_].store(true, std::memory_order_release); }

 private:
  [[nodiscard]] bool self_closed() const {
    return shared_->closed[side_].load(std::memory_order_acquire);
  }
  [[nodiscard]] bool peer_gone() const {
    return shared_->closed[1 - side_].load(std::memory_order_acquire) ||
           shared_->cut.load(std::memory_order_acquire);
  }
  StreamPair::Channel& outbound() { return shared_->channel[side_]; }
  StreamPair::Channel& inbound() { return shared_->channel[1 - side_]; }
  [[nodiscard]] const StreamPair::Channel& inbound() const { return shared_->channel[1 - side_]; }

  std::shared_ptr<StreamPair::Shared> shared_;
  std::size_t side_;
};

}  // namespace

StreamPair::StreamPair()
    : shared_(std::make_shared<Shared>()),
      a_(std::make_unique<PairEnd>(shared_, 0)),
      b_(std::make_unique<PairEnd>(shared_, 1)) {}

std::unique_ptr<ByteStream> StreamPair::take_a() {
  return std::move(a_);
}
std::unique_ptr<ByteStream> StreamPair::take_b() {
  return std::move(b_);
}

void StreamPair::drop_next(Direction dir, std::size_t bytes) {
  shared_->channel[index_of(dir)].drop_next.fetch_add(bytes, std::memory_order_acq_rel);
}

void StreamPair::corrupt_next(Direction dir) {
  shared_->channel[index_of(dir)].corrupt_next.fetch_add(1, std::memory_order_acq_rel);
}

void StreamPair::set_stalled(Direction dir, bool stalled) {
  shared_->channel[index_of(dir)].stalled.store(stalled, std::memory_order_release);
}

void StreamPair::disconnect() {
  shared_->cut.store(true, std::memory_order_release);
}

std::size_t StreamPair::in_flight(Direction dir) const {
  return shared_->channel[index_of(dir)].ring.size();
}

}  // namespace forklift::hal
