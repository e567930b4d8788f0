// Real-time scheduling for --realtime runs and `bench realtime` (composition root only).
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

#include "realtime_meter.hpp"

namespace rowfeed::tools {

RealtimeGrant request_realtime(int priority) {
  RealtimeGrant g;
  if (priority <= 0) {
    g.note = "normal scheduler (no real-time priority asked)";
    return g;
  }
  g.locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  const std::string lock_note = g.locked ? "memory locked" : std::string("mlockall refused: ") + std::strerror(errno);
  sched_param sp{};
  sp.sched_priority = priority;
  g.fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
  g.note = g.fifo ? "SCHED_FIFO " + std::to_string(priority) + ", " + lock_note
                  : std::string("SCHED_FIFO refused (") + std::strerror(errno) + "), normal scheduler, " + lock_note;
  return g;
}

}  // namespace rowfeed::tools
