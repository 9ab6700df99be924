#pragma once
// Errors are values. Result<T> holds either a T or an Error; Error carries a code, the errno seen
// (0 if none) and a static description, so building and copying one never allocates: it is safe on
// the loop thread. Code at the edges (configuration, command line) turns Errors into messages.
#include <cassert>
#include <utility>
#include <variant>

namespace forklift {

enum class ErrorCode {
  kWouldBlock,    // nothing to read / no room to write right now (non-blocking I/O)
  kDisconnected,  // the peer closed or the device went away
  kTimeout,       // a bounded wait ran out
  kIo,            // a system call failed; see sys_errno
  kInvalidArgument,
  kNotSupported,
  kBusOff,     // CAN controller is bus-off
  kDropped,    // the frame was dropped after bounded retries (queue full)
  kMalformed,  // bytes or a frame did not decode
  kNotFound,
};

const char* to_string(ErrorCode code);

struct Error {
  ErrorCode code;
  int sys_errno = 0;
  const char* what = "";  // static string literal, never owned
};

// The error of a malformed argument; `what` is a string literal.
inline Error invalid_argument(const char* what) {
  return Error{ErrorCode::kInvalidArgument, 0, what};
}

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value)
      : v_(std::move(value)) {}       // NOLINT(google-explicit-constructor): ergonomic return
  Result(Error error) : v_(error) {}  // NOLINT(google-explicit-constructor)

  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & {
    assert(ok());
    return std::get<0>(v_);
  }
  const T& value() const& {
    assert(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    assert(ok());
    return std::get<0>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  [[nodiscard]] const Error& error() const {
    assert(!ok());
    return std::get<1>(v_);
  }
  T value_or(T fallback) const { return ok() ? std::get<0>(v_) : std::move(fallback); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(error), ok_(false) {}  // NOLINT(google-explicit-constructor)
  [[nodiscard]] bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  [[nodiscard]] const Error& error() const {
    assert(!ok_);
    return error_;
  }

 private:
  Error error_{ErrorCode::kIo};
  bool ok_ = true;
};

inline Result<void> ok() {
  return {};
}

}  // namespace forklift
