#include "hal/can_bus.hpp"
#include "hal/result.hpp"

namespace forklift {

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kWouldBlock: return "would block";
    case ErrorCode::kDisconnected: return "disconnected";
    case ErrorCode::kTimeout: return "timeout";
    case ErrorCode::kIo: return "i/o error";
    case ErrorCode::kInvalidArgument: return "invalid argument";
    case ErrorCode::kNotSupported: return "not supported";
    case ErrorCode::kBusOff: return "bus off";
    case ErrorCode::kDropped: return "dropped";
    case ErrorCode::kMalformed: return "malformed";
    case ErrorCode::kNotFound: return "not found";
  }
  return "unknown error";
}

namespace hal {
const char* to_string(CanErrorKind kind) {
  switch (kind) {
    case CanErrorKind::kBusOff: return "bus-off";
    case CanErrorKind::kControllerProblem: return "controller problem";
    case CanErrorKind::kRestarted: return "restarted";
    case CanErrorKind::kTxTimeout: return "tx timeout";
    case CanErrorKind::kRxOverflow: return "rx overflow";
    case CanErrorKind::kProtocol: return "protocol error";
  }
  return "unknown";
}
}  // namespace hal

}  // namespace forklift
