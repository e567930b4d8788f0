#!/usr/bin/env bash
# Usage: plant_link.sh ROWFEED CASE. Starts `rowfeed plant-server` on a free loopback port
# and runs one case against it: lockstep | realtime | mbpoll | pymodbus | killed.
set -uo pipefail
BIN=$1; CASE=$2
TMP=$(mktemp -d); SRV=
cleanup() { [ -n "$SRV" ] && kill "$SRV" 2>/dev/null; wait 2>/dev/null; rm -rf "$TMP"; }
trap cleanup EXIT
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
PORT=$(free_port); EP=127.0.0.1:$PORT
start_server() {  # extra args
  "$BIN" plant-server --listen "$EP" --tray 72 --seed 7 --score-out "$TMP/server.json" "$@" >"$TMP/server.log" 2>&1 &
  SRV=$!
  for _ in $(seq 100); do grep -q listening "$TMP/server.log" 2>/dev/null && return 0; sleep 0.05; done
  echo "server did not start"; cat "$TMP/server.log"; exit 1
}
stop_server() { kill -TERM "$SRV"; wait "$SRV"; SRV=; }
fail() { echo "FAIL: $*"; exit 1; }

case "$CASE" in
lockstep)
  "$BIN" run --hal sim --program feeder --tray 72 --seed 7 --score-out "$TMP/sim.json" >"$TMP/sim.log" || fail "sim run"
  start_server --lockstep
  "$BIN" run --hal modbus --endpoint "$EP" --lockstep --program feeder --tray 72 --seed 7 >"$TMP/mb.log" \
    || { cat "$TMP/mb.log"; fail "modbus run"; }
  stop_server
  cat "$TMP/mb.log" "$TMP/server.log"
  grep -q '"cells": 72' "$TMP/server.json" || fail "no 72-cell score from the server"
  cmp "$TMP/sim.json" "$TMP/server.json" || fail "modbus lockstep outcomes differ from the sim backend"
  # Same scan count on both sides: the task ran the same schedule.
  [ "$(grep -o '[0-9]* scans' "$TMP/sim.log")" = "$(grep -o '[0-9]* scans' "$TMP/mb.log")" ] || fail "scan counts differ"
  echo "lockstep: bit-identical seedling outcomes";;
mbpoll)
  command -v mbpoll >/dev/null || { echo "mbpoll not installed: skipped"; exit 0; }
  start_server --lockstep
  # Homing over the link for 3000 scans; mbpoll then reads the horizontal status block.
  "$BIN" run --hal modbus --endpoint "$EP" --lockstep --program homing --cycles 3000 >"$TMP/mb.log" || fail "run"
  out=$(mbpoll -m tcp -p "$PORT" -a 1 -t 3 -r 11 -c 10 -0 -1 127.0.0.1 2>&1) || fail "mbpoll: $out"
  echo "$out"
  # -0: 0-based. Register 11 (block +1) is the command sequence: the axis took commands.
  seq=$(echo "$out" | awk -F'[][]' '/^\[11\]/{print $3}' | tr -d ': ')
  [ -n "$seq" ] && [ "$seq" -gt 0 ] || fail "no command sequence seen ($seq)"
  di=$(mbpoll -m tcp -p "$PORT" -a 1 -t 1 -r 0 -c 14 -0 -1 127.0.0.1 2>&1) || fail "mbpoll di: $di"
  echo "$di" | grep -q '^\[12\]:[[:space:]]*1' || fail "I_ESTOP_OK (DI 12) should read 1"
  # A write to an input register's neighbour (an input, holding 200 is not an output) is refused.
  mbpoll -m tcp -p "$PORT" -a 1 -t 4 -r 200 -0 127.0.0.1 5 >"$TMP/w.log" 2>&1 && fail "write to a non-output accepted"
  grep -qi "illegal data address" "$TMP/w.log" || { cat "$TMP/w.log"; fail "expected an exception"; }
  echo "mbpoll: sees the axes move, writes to non-outputs refused";;
pymodbus)
  /usr/bin/python3 -c 'import pymodbus' 2>/dev/null || { echo "python3-pymodbus not installed: skipped"; exit 0; }
  start_server
  "$BIN" run --hal modbus --endpoint "$EP" --realtime --program feeder --tray 72 --max-time 20 >"$TMP/mb.log" 2>&1 &
  RUN=$!
  sleep 1.5
  /usr/bin/python3 - "$PORT" <<'PY' || fail "pymodbus client"
import sys
from pymodbus.client import ModbusTcpClient
c = ModbusTcpClient("127.0.0.1", port=int(sys.argv[1]))
assert c.connect()
# Back door: force discrete input 12 (I_ESTOP_OK) to 0: the E-stop chain opens.
r = c.write_coil(1112, False, slave=1); assert not r.isError(), r
r = c.write_coil(1012, True, slave=1); assert not r.isError(), r
r = c.write_register(40, 1, slave=1)  # an input register: not writable by protocol, or refused
print("forced I_ESTOP_OK off")
c.close()
PY
  wait $RUN; rc=$?
  cat "$TMP/mb.log"
  [ $rc -eq 3 ] && grep -q "ALARM ESTOP" "$TMP/mb.log" || fail "firmware did not react with ESTOP (rc $rc)"
  echo "pymodbus: forced input, firmware raised ESTOP";;
killed)
  start_server
  "$BIN" run --hal modbus --endpoint "$EP" --realtime --program feeder --tray 72 --max-time 20 >"$TMP/mb.log" 2>&1 &
  RUN=$!
  sleep 1.5
  kill -KILL "$SRV"; wait "$SRV" 2>/dev/null; SRV=
  wait $RUN; rc=$?
  cat "$TMP/mb.log"
  [ $rc -eq 3 ] && grep -q "ALARM HAL_FAULT" "$TMP/mb.log" || fail "no HAL_FAULT after the server died (rc $rc)"
  echo "killed: firmware went safe with HAL_FAULT";;
*) fail "unknown case $CASE";;
esac
