#include "firmware/iec.hpp"

#include <algorithm>

namespace rowfeed::firmware {
namespace {
Duration preset(Duration pt) { return std::max(pt, Duration::zero()); }
int clamp_int(int v) { return std::clamp(v, kIntMin, kIntMax); }
}  // namespace

bool TON::operator()(bool in, Duration pt, Duration now) {
  pt = preset(pt);
  if (!in) {
    running_ = false;
    q = false;
    et = Duration::zero();
    return q;
  }
  if (!running_) {
    running_ = true;
    start_ = now;
  }
  et = std::min(now - start_, pt);
  q = et >= pt;
  return q;
}

bool TOF::operator()(bool in, Duration pt, Duration now) {
  pt = preset(pt);
  if (in) {
    running_ = false;
    q = true;
    et = Duration::zero();
    return q;
  }
  if (q && !running_) {
    running_ = true;
    start_ = now;
  }
  if (running_) {
    et = std::min(now - start_, pt);
    if (et >= pt) {
      running_ = false;
      q = false;
    }
  }
  return q;
}

bool TP::operator()(bool in, Duration pt, Duration now) {
  pt = preset(pt);
  if (!running_ && in && !prev_in_ && pt > Duration::zero()) {
    running_ = true;
    start_ = now;
  }
  if (running_) {
    et = std::min(now - start_, pt);
    if (et >= pt) running_ = false;
  }
  if (!running_ && !in) et = Duration::zero();
  q = running_;
  prev_in_ = in;
  return q;
}

bool R_TRIG::operator()(bool clk) {
  q = clk && !m_;
  m_ = clk;
  return q;
}

bool F_TRIG::operator()(bool clk) {
  q = !clk && prev_clk_;
  prev_clk_ = clk;
  return q;
}

bool CTU::operator()(bool cu, bool reset, int pv) {
  const bool edge = cu && !prev_cu_;
  prev_cu_ = cu;
  if (reset) {
    cv = 0;
  } else if (edge && cv < kIntMax) {
    ++cv;
  }
  q = cv >= pv;
  return q;
}

bool CTD::operator()(bool cd, bool load, int pv) {
  const bool edge = cd && !prev_cd_;
  prev_cd_ = cd;
  if (load) {
    cv = clamp_int(pv);
  } else if (edge && cv > kIntMin) {
    --cv;
  }
  q = cv <= 0;
  return q;
}

CTUD::Out CTUD::operator()(bool cu, bool cd, bool reset, bool load, int pv) {
  const bool up = cu && !prev_cu_;
  const bool down = cd && !prev_cd_;
  prev_cu_ = cu;
  prev_cd_ = cd;
  if (reset) {
    cv = 0;
  } else if (load) {
    cv = clamp_int(pv);
  } else if (!(up && down)) {
    if (up && cv < kIntMax) {
      ++cv;
    } else if (down && cv > kIntMin) {
      --cv;
    }
  }
  qu = cv >= pv;
  qd = cv <= 0;
  return Out{qu, qd};
}

bool SR::operator()(bool s, bool r) {
  q1 = s || (!r && q1);
  return q1;
}

bool RS::operator()(bool s, bool r) {
  q1 = !r && (s || q1);
  return q1;
}

}  // namespace rowfeed::firmware
