#include "hal/realtime/asio_clock.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

namespace rowfeed::hal::realtime {

struct AsioClock::Impl {
  boost::asio::io_context io;
  boost::asio::steady_timer timer{io};
};

AsioClock::AsioClock() : impl_(std::make_unique<Impl>()), start_(std::chrono::steady_clock::now()) {}
AsioClock::~AsioClock() = default;

Duration AsioClock::now() const {
  return std::chrono::duration_cast<Duration>(std::chrono::steady_clock::now() - start_);
}

Duration AsioClock::wait_until(Duration deadline) {
  ++waits_;
  const auto at = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(deadline);
  if (std::chrono::steady_clock::now() < at) {
    impl_->timer.expires_at(at);
    boost::system::error_code ec;
    impl_->timer.wait(ec);
  }
  const Duration reached = now();
  if (reached - deadline > max_late_) max_late_ = reached - deadline;
  return reached;
}

}  // namespace rowfeed::hal::realtime
