#pragma once
/// \file The Modbus TCP backend: the machine's I/O on a remote device (a PLC acting as
/// Modbus TCP server, remote I/O, or `rowfeed plant-server`), through libmodbus.
///
/// Each scan: read() polls every input in as few requests as the map allows (one per
/// contiguous range and table); write() sends the coils in one request per contiguous run,
/// then the holding registers (axis command blocks, analog outputs, the lockstep step
/// request) likewise. Each request waits at most the map's response timeout.
///
/// Link supervision (wall clock, steady): a failed request closes the link; reconnects are
/// tried at most every back-off interval (doubling from reconnect_min_ms to reconnect_max_ms).
/// When no complete input exchange succeeded for longer than watchdog_ms, the backend goes to
/// `error` (ErrorKind::timeout, or ErrorKind::connection when the link is down) and stays
/// there, outputs safe, until deactivate() + activate() (a fault reset), even if the link
/// came back. Once it is back the inputs are read again (fresh), so that the program can see
/// a reset button wired to the device. A Modbus exception response is ErrorKind::device.
///
/// Axis commands (see io_map.hpp for the block): a scan's calls on one axis are queued; a
/// set of at most kMaxAxisCommands goes out only when the controller has acknowledged the
/// previous one (status +1 == its sequence), so sets are never overwritten, and commands
/// arrive in call order over consecutive acknowledged sets. Until the acknowledgement the
/// axis reports busy, not done. A set unacknowledged for longer than watchdog_ms, or more
/// than kMaxQueuedCommands waiting, is ErrorKind::device.
///
/// Lockstep (a map with "lockstep" and lockstep=true): write() ends with step = ack + 1, and
/// the server advances its plant one period before it answers. The plant then waits for the
/// controller, so nothing is late in wall time: the response timeout is at least
/// kLockstepResponseTimeoutMs and the watchdog at least kLockstepWatchdogMs, so that a host
/// busy with other work for a moment does not close the link and lose a step.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hal/backend.hpp"
#include "hal/modbus_tcp/io_map.hpp"
#include "hal/symbol_table.hpp"

namespace rowfeed::hal::modbus_tcp {

struct Endpoint {
  std::string host = "127.0.0.1";
  int port = 502;
  /// "HOST:PORT"; throws ConfigError on anything else.
  static Endpoint parse(std::string_view text);
};

/// Counters of the link, for tools and tests.
struct LinkStats {
  std::uint64_t requests = 0, failures = 0, exceptions = 0, connects = 0, connect_failures = 0;
  std::uint64_t exchanges = 0;  ///< scans whose every input request succeeded
  std::uint64_t max_axis_queue = 0;  ///< most calls one axis had waiting at a write (> 2: sets were split)
};

class ModbusBackend : public hal::Backend {
 public:
  static constexpr int kLockstepResponseTimeoutMs = 1000;
  static constexpr int kLockstepWatchdogMs = 3000;

  ModbusBackend(const hal::SymbolTable& symbols, IoMap map, Endpoint endpoint, bool lockstep = false,
                std::string origin = "io map");
  ~ModbusBackend() override;
  ModbusBackend(const ModbusBackend&) = delete;
  ModbusBackend& operator=(const ModbusBackend&) = delete;

  /// Checks that the map covers every I/O symbol and axis (ErrorKind::config otherwise) and
  /// connects once (a refused connection is not a config error: activate() still succeeds
  /// and the watchdog decides).
  Status init() override;
  Status activate() override;
  /// Writes the safe outputs and a stop to each axis (best effort), then `inactive`.
  Status deactivate() override;
  Status status() const override { return status_; }

  void read(Duration now, Duration period) override;
  void write(Duration now, Duration period) override;

  DigitalInput* digital_input(std::string_view symbol) override;
  DigitalOutput* digital_output(std::string_view symbol) override;
  AnalogInput* analog_input(std::string_view symbol) override;
  AnalogOutput* analog_output(std::string_view symbol) override;
  PulseAxis* pulse_axis(std::string_view axis) override;

  const LinkStats& stats() const { return stats_; }
  bool connected() const;
  /// Steps acknowledged by the server (lockstep).
  std::uint16_t last_ack() const { return ack_; }

  struct Impl;

 private:
  using Clock = std::chrono::steady_clock;
  bool ensure_connected();
  void drop_link(const char* what);
  bool read_inputs();
  bool write_outputs(bool safe, bool preempt = false);
  void fail(ErrorKind kind, std::string why);

  hal::SymbolTable symbols_;
  IoMap map_;
  Endpoint endpoint_;
  bool lockstep_;
  std::string origin_;
  Status status_;
  std::unique_ptr<Impl> impl_;
  LinkStats stats_;
  Clock::time_point last_fresh_{};
  Clock::time_point next_connect_{};
  int backoff_ms_ = 0;
  std::uint16_t ack_ = 0;
  bool ack_known_ = false;
};

}  // namespace rowfeed::hal::modbus_tcp
