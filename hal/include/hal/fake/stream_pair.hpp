#pragma once
// Two connected in-memory ByteStreams, like a socketpair: what one end writes the other reads.
// One lock-free byte ring per direction, so each end may live on its own thread (the simulated
// device on one, the driver on the other). Allocates once, in the constructor.
//
// Faults, settable from any thread at any time, act on one direction:
//   drop_next(dir, n)   the next n bytes written are lost (the writer is told they went out)
//   corrupt_next(dir)   the next byte written arrives with all its bits flipped
//   set_stalled(dir, s) the reader sees nothing new while stalled; bytes queue up meanwhile
//   disconnect()        the cable is cut: each end reads what was already in flight, then gets
//                       kDisconnected, as after close() of the peer
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "hal/byte_stream.hpp"
#include "hal/utility/spsc_ring.hpp"

namespace forklift::hal {

class StreamPair {
 public:
  static constexpr std::size_t kCapacity = std::size_t{1} << 16;  // bytes in flight per direction
  enum class Direction : std::uint8_t { kAtoB, kBtoA };

  StreamPair();

  // Each end exactly once (nullptr afterwards). The ends keep the shared state alive, so they may
  // outlive this object.
  std::unique_ptr<ByteStream> take_a();
  std::unique_ptr<ByteStream> take_b();

  void drop_next(Direction dir, std::size_t bytes);
  void corrupt_next(Direction dir);
  void set_stalled(Direction dir, bool stalled);
  void disconnect();
  // Bytes written and not yet read (approximate while both ends are active).
  [[nodiscard]] std::size_t in_flight(Direction dir) const;

  struct Channel {
    hal::SpscRing<std::uint8_t, kCapacity> ring;
    std::atomic<std::size_t> drop_next{0};
    std::atomic<std::size_t> corrupt_next{0};
    std::atomic<bool> stalled{false};
  };
  struct Shared {
    Channel channel[2];                            // [0]: a -> b, [1]: b -> a
    std::atomic<bool> closed[2] = {false, false};  // end a / end b called close()
    std::atomic<bool> cut{false};
  };

 private:
  std::shared_ptr<Shared> shared_;
  std::unique_ptr<ByteStream> a_;
  std::unique_ptr<ByteStream> b_;
};

}  // namespace forklift::hal
