#!/usr/bin/env bash
# Installs the Debian 12 packages RowFeed builds with, when missing. As root it runs
# apt-get itself; otherwise it prints the one line to run and fails.
set -euo pipefail
PKGS=(build-essential cmake ninja-build libboost-dev libeigen3-dev libspdlog-dev
      nlohmann-json3-dev catch2 libcli11-dev libmodbus-dev libedit-dev libsqlite3-dev pkg-config
      sigrok-cli librsvg2-bin)  # the last two: test dependencies (trace and plot tests)
# Independent Modbus peers and the timer-latency reference, used by tests only (--test).
TEST_PKGS=(mbpoll python3-pymodbus rt-tests
           slurmctld slurmd slurm-client munge parallel)  # the last five: the sweep's Slurm and GNU parallel tests
# The sanitizer and fuzzing stage (scripts/sanitize.sh, --sanitize): clang 14 with its
# sanitizer and libFuzzer runtimes, and llvm-symbolizer for readable stack traces.
SANITIZE_PKGS=(clang libclang-rt-14-dev llvm)
[ "${1:-}" = "--test" ] && PKGS+=("${TEST_PKGS[@]}")
[ "${1:-}" = "--sanitize" ] && PKGS+=("${SANITIZE_PKGS[@]}")
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "rowfeed: missing Debian packages; run:" >&2
  echo "  sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
echo "rowfeed: installing ${missing[*]}" >&2
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
