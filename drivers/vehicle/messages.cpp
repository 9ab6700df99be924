#include "vehicle/messages.hpp"

namespace forklift::vehicle {

const char* to_string(Direction direction) {
  switch (direction) {
    case Direction::kNeutral:
      return "NEUTRAL";
    case Direction::kForward:
      return "FORWARD";
    case Direction::kReverse:
      return "REVERSE";
  }
  return "?";
}

const char* to_string(ControllerState state) {
  switch (state) {
    case ControllerState::kStarting:
      return "STARTING";
    case ControllerState::kRunning:
      return "RUNNING";
    case ControllerState::kStopping:
      return "STOPPING";
    case ControllerState::kFault:
      return "FAULT";
  }
  return "?";
}

const char* to_string(Mode mode) {
  switch (mode) {
    case Mode::kManual:
      return "MANUAL";
    case Mode::kReady:
      return "READY";
    case Mode::kActive:
      return "ACTIVE";
    case Mode::kFault:
      return "FAULT";
  }
  return "?";
}

const char* to_string(Reason reason) {
  switch (reason) {
    case Reason::kNone:
      return "NONE";
    case Reason::kWaitEnableEdge:
      return "WAIT_ENABLE_EDGE";
    case Reason::kCommandTimeout:
      return "COMMAND_TIMEOUT";
    case Reason::kBadCrc:
      return "BAD_CRC";
    case Reason::kBadCounter:
      return "BAD_COUNTER";
    case Reason::kEstop:
      return "ESTOP";
    case Reason::kOverrideActive:
      return "OVERRIDE_ACTIVE";
    case Reason::kOverrideLatched:
      return "OVERRIDE_LATCHED";
    case Reason::kManualMode:
      return "MANUAL_MODE";
    case Reason::kActuatorFault:
      return "ACTUATOR_FAULT";
  }
  return "?";
}

}  // namespace forklift::vehicle
