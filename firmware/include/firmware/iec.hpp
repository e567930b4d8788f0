#pragma once
/// \file IEC 61131-3 standard function blocks (§2.5.2.3 of the 2nd edition): timers, edge
/// detectors, counters, bistables. Call each instance once per scan; timers take the scan's
/// `now` (simulated time) and never read a clock.
///
/// Timer resolution is the scan: a timer's output changes at the first scan whose `now` has
/// reached the preset, so TON(PT = 5 ms) at a 1 ms scan sets Q on the 6th scan with IN high
/// (ET = 0, 1, ... 5 ms). A negative PT counts as 0.
#include <cstdint>

#include "hal/clock.hpp"

namespace rowfeed::firmware {

using hal::Duration;

/// On-delay: Q rises once IN has been true for PT; IN false resets Q and ET at once.
/// PT = 0: Q follows IN in the same call. ET (elapsed) stops at PT.
struct TON {
  bool q = false;
  Duration et{};
  bool operator()(bool in, Duration pt, Duration now);

 private:
  bool running_ = false;
  Duration start_{};
};

/// Off-delay: Q follows IN's rise at once and falls PT after IN falls (a rise in between
/// cancels). PT = 0: Q follows IN. ET counts from the fall and stays at PT until IN rises.
struct TOF {
  bool q = false;
  Duration et{};
  bool operator()(bool in, Duration pt, Duration now);

 private:
  bool running_ = false;
  Duration start_{};
};

/// Pulse: a rising edge of IN (while no pulse runs) gives Q for exactly PT; not retriggerable
/// while running; IN may fall meanwhile. ET holds PT after the pulse while IN stays true and
/// returns to 0 when IN is false. PT = 0: no pulse. A TRUE IN on the first call is an edge.
struct TP {
  bool q = false;
  Duration et{};
  bool operator()(bool in, Duration pt, Duration now);

 private:
  bool running_ = false;
  bool prev_in_ = false;
  Duration start_{};
};

/// Rising edge. The memory starts FALSE, so CLK = TRUE on the first call is an edge.
struct R_TRIG {
  bool q = false;
  bool operator()(bool clk);

 private:
  bool m_ = false;
};

/// Falling edge. The memory starts as "CLK was FALSE" (IEC's M := 1), so CLK = FALSE on the
/// first call does not fire; only a TRUE -> FALSE change does.
struct F_TRIG {
  bool q = false;
  bool operator()(bool clk);

 private:
  bool prev_clk_ = false;
};

/// INT range the counters saturate at (IEC counters count in INT).
inline constexpr int kIntMax = 32767;
inline constexpr int kIntMin = -32768;

/// Up counter: CV + 1 on each rising edge of CU (edge memory starts FALSE), up to +32767;
/// RESET (dominant) sets CV = 0. Q = CV >= PV.
struct CTU {
  int cv = 0;
  bool q = false;
  bool operator()(bool cu, bool reset, int pv);

 private:
  bool prev_cu_ = false;
};

/// Down counter: CV - 1 on each rising edge of CD, down to -32768; LOAD sets CV = PV.
/// Q = CV <= 0.
struct CTD {
  int cv = 0;
  bool q = false;
  bool operator()(bool cd, bool load, int pv);

 private:
  bool prev_cd_ = false;
};

/// Up/down counter: RESET (CV = 0) beats LOAD (CV = PV); simultaneous CU and CD edges
/// cancel. QU = CV >= PV, QD = CV <= 0.
struct CTUD {
  struct Out {
    bool qu = false;
    bool qd = false;
  };
  int cv = 0;
  bool qu = false;
  bool qd = false;
  Out operator()(bool cu, bool cd, bool reset, bool load, int pv);

 private:
  bool prev_cu_ = false;
  bool prev_cd_ = false;
};

/// Set-dominant bistable: Q1 = S1 OR (NOT R AND Q1).
struct SR {
  bool q1 = false;
  bool operator()(bool s, bool r);
};

/// Reset-dominant bistable: Q1 = NOT R1 AND (S OR Q1).
struct RS {
  bool q1 = false;
  bool operator()(bool s, bool r);
};

}  // namespace rowfeed::firmware
