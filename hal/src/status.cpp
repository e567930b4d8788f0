#include "hal/status.hpp"

namespace rowfeed::hal {

const char* to_string(State s) {
  switch (s) {
    case State::unconfigured: return "unconfigured";
    case State::inactive: return "inactive";
    case State::active: return "active";
    case State::error: return "error";
  }
  return "?";
}

const char* to_string(ErrorKind e) {
  switch (e) {
    case ErrorKind::none: return "none";
    case ErrorKind::config: return "config";
    case ErrorKind::connection: return "connection";
    case ErrorKind::timeout: return "timeout";
    case ErrorKind::device: return "device";
  }
  return "?";
}

}  // namespace rowfeed::hal
