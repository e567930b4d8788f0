#!/usr/bin/env bash
# Usage: bad_input.sh ROWFEED GROUP. Issue #14: every bad input is refused with exactly one
# line on stderr naming what is wrong and exit code 2; a failed write exits 4 with one line;
# outputs appear whole or not at all. One CTest case per GROUP:
#   nesting | usage | numbers | config | recipe | stepper | writes | atomic
set -uo pipefail
BIN=$1; GROUP=$2
SRC=$(cd "$(dirname "$0")/../.." && pwd)
TMP=$(mktemp -d); PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$TMP"; }
trap cleanup EXIT
FAILS=0
fail() { echo "FAIL: $*"; FAILS=$((FAILS + 1)); }

# expect RC 'TEXT' CMD...: CMD exits RC, writes exactly one line on stderr, and that line
# contains TEXT (fixed string). Runs from the repository root, under a time limit.
expect() {
  local rc=$1 text=$2; shift 2
  (cd "$SRC" && timeout 120 "$@") >"$TMP/out" 2>"$TMP/err"
  local got=$?
  local lines; lines=$(wc -l <"$TMP/err")
  if [ "$got" -ne "$rc" ]; then
    fail "$* exited $got, not $rc; stderr: $(head -c 400 "$TMP/err")"
  elif [ "$lines" -ne 1 ]; then
    fail "$* wrote $lines lines on stderr, not 1: $(head -c 400 "$TMP/err")"
  elif ! grep -qF -- "$text" "$TMP/err"; then
    fail "$*: stderr '$(cat "$TMP/err")' does not contain '$text'"
  else
    echo "ok ($got): $* -> $(cat "$TMP/err")"
  fi
}

# A copy of the configuration folder (with the data folder beside it) to break one file of.
config_copy() {
  rm -rf "$TMP/cfg" "$TMP/data"
  cp -r "$SRC/config" "$TMP/cfg"
  ln -s "$SRC/data" "$TMP/data"
}

# set_json FILE PYTHON: rewrite a JSON file with a python expression on `j`.
set_json() {
  python3 - "$1" "$2" <<'EOF'
import json, sys
path, expr = sys.argv[1], sys.argv[2]
j = json.load(open(path))
exec(expr)
json.dump(j, open(path, "w"), indent=1)
EOF
}

B=$BIN
case "$GROUP" in
nesting)
  # 100,000 '[' overflowed the stack of a recursive copy; refused while parsing.
  config_copy
  python3 -c "print('{\"x\": ' + '[' * 100000 + ']' * 100000 + '}')" >"$TMP/cfg/sim.json"
  expect 2 "cfg/sim.json: nested deeper than 64 levels of arrays and objects" \
    "$B" cycletest --config-dir "$TMP/cfg" --rates 24 --trays 1 --no-progress
  python3 -c "print('[' * 100000 + ']' * 100000)" >"$TMP/deep.json"
  expect 2 "deep.json: nested deeper than 64 levels" "$B" dem --params "$TMP/deep.json" --depth 34 --clamp-start 4
  expect 2 "deep.json: nested deeper than 64 levels" \
    "$B" cycletest --plug dem --dem-params "$TMP/deep.json" --rates 24 --trays 1 --no-progress
  # A --dem-params file is named in its messages.
  echo '{"inertia_scale": -1}' >"$TMP/p.json"
  expect 2 "p.json: inertia_scale: expected a number in [1, 100], got -1" \
    "$B" cycletest --plug dem --dem-params "$TMP/p.json" --rates 24 --trays 1 --no-progress
  python3 -c "print('[' * 30000 + ']' * 30000)" >"$TMP/deep30k.json"
  expect 2 "deep30k.json: nested deeper than 64 levels" "$B" dem --params "$TMP/deep30k.json" --depth 34 --clamp-start 4
  # A line of a picks file is read through the same parser.
  python3 -c "print('[' * 100000 + ']' * 100000)" >"$TMP/deep.jsonl"
  expect 2 "deep.jsonl:1: nested deeper than 64 levels" "$B" dem --replay "$TMP/deep.jsonl" --pick 1
  ;;
usage)
  # CLI11's own exit codes (105, 106, 109) and its second line are gone: 2 and one line.
  expect 2 "rowfeed: --tray: 99 not in {72,105,128}" "$B" cycletest --tray 99
  expect 2 "unknown subcommand 'cycletset' (did you mean 'cycletest'?); subcommands: run, cycletest, faults, step" \
    "$B" cycletset
  expect 2 "rowfeed: a subcommand is required; subcommands: run, cycletest" "$B"
  expect 2 "rowfeed bench: a subcommand is required; subcommands: realtime, dem, scan, cycletest" "$B" bench
  expect 2 "--frobnicate" "$B" cycletest --frobnicate
  expect 2 "--rates" "$B" cycletest --rates
  expect 2 "--program: bogus not in {homing,feeder}" "$B" run --program bogus
  expect 2 "--log-level" "$B" run --log-level loud
  expect 2 "rowfeed: --json: an empty value" "$B" cycletest --json ""
  expect 2 "rowfeed: --recipe: an empty value" "$B" cycletest --recipe ""
  expect 2 "rowfeed: --config-dir: an empty value" "$B" run --config-dir ""
  "$B" --help >/dev/null 2>&1 || fail "rowfeed --help did not exit 0"
  "$B" cycletest --help >/dev/null 2>&1 || fail "rowfeed cycletest --help did not exit 0"
  "$B" --version >/dev/null 2>&1 || fail "rowfeed --version did not exit 0"
  [ "$("$B" cycletest --help 2>&1 | grep -c -- --rates)" -ge 1 ] || fail "--help does not list --rates"
  ;;
numbers)
  # NaN passed every range check (each comparison with it is false); overflow wrapped.
  expect 2 "--rates: item 1 of 'nan': nan is not a finite number" "$B" cycletest --rates nan
  expect 2 "--rates: item 2 of '16,,20': expected a number in [0.5, 120] /min, got an empty value" \
    "$B" cycletest --rates 16,,20
  expect 2 "--rates: item 1 of '200': 200 not in [0.5, 120] /min" "$B" cycletest --rates 200
  expect 2 "--rates: item 1 of '0x18': '0x18' is not a decimal number" "$B" cycletest --rates 0x18
  expect 2 "--rates: item 2 of '16,fast': 'fast' is not a number" "$B" cycletest --rates 16,fast
  expect 2 "--seed: '-1' is not a seed" "$B" cycletest --seed -1
  expect 2 "--seed: '18446744073709551616' is not a seed" "$B" cycletest --seed 18446744073709551616
  expect 2 "--trays: 0 not in 1..100" "$B" trace --trays 0 --vcd "$TMP/t.vcd"
  expect 2 "--trays: '1.5' is not a whole number" "$B" cycletest --trays 1.5
  expect 2 "--max-time: nan is not a finite number" "$B" run --max-time nan
  expect 2 "--max-time: 1e10 not in [0.001, 1e+06] s" "$B" run --max-time 1e10
  expect 2 "--max-time: inf is not a finite number" "$B" run --max-time inf
  expect 2 "--rates: item 1 of 'nan': nan is not a finite number" \
    "$B" plot --kind rates --rates nan --out "$TMP/r.svg"
  [ -e "$TMP/r.svg" ] && fail "plot --rates nan wrote $TMP/r.svg"
  expect 2 "--rate: nan is not a finite number" "$B" trace --rate nan --vcd "$TMP/t.vcd"
  expect 2 "--sample-hz: 0 not in [0.01, 10000] Hz" "$B" trace --sample-hz 0 --vcd "$TMP/t.vcd"
  expect 2 "--moisture: -50 not in [5, 90] %" "$B" dem --moisture -50 --depth 34 --clamp-start 4
  expect 2 "--root-binding: -1 not in [0.05, 5]" "$B" dem --root-binding -1 --depth 34 --clamp-start 4
  expect 2 "--height: -1 not in [10, 200] mm" "$B" dem --height -1 --depth 34 --clamp-start 4
  expect 2 "--tray: 99 not in {72,105,128}" "$B" dem --tray 99 --depth 34 --clamp-start 4
  expect 2 "dem: --small: only with --validate" "$B" dem --small --depth 34 --clamp-start 4
  expect 2 "dem: --engine: --validate runs both engines" "$B" dem --validate --engine fast
  expect 2 "--connect-timeout: nan is not a finite number" "$B" run --hal modbus --connect-timeout nan
  expect 2 "--cycles: -5 not in 0..1000000000000" "$B" run --cycles -5
  expect 2 "fault 'h_home:stuck_off@1e300': expected a time in [0, 1e6] s after '@', got '1e300'" \
    "$B" cycletest --fault h_home:stuck_off@1e300
  [ -e "$TMP/t.vcd" ] && fail "a refused trace wrote $TMP/t.vcd"
  ;;
config)
  # plant_models.json must be an object of known sections with known keys in their ranges.
  run_ct() { expect 2 "$1" "$B" cycletest --config-dir "$TMP/cfg" --rates 24 --trays 1 --no-progress; }
  config_copy; echo '[1,2]' >"$TMP/cfg/plant_models.json"
  run_ct "cfg/plant_models.json: expected an object, got [1,2]"
  config_copy; echo '5' >"$TMP/cfg/plant_models.json"
  run_ct "cfg/plant_models.json: expected an object, got 5"
  config_copy; echo 'null' >"$TMP/cfg/plant_models.json"
  run_ct "cfg/plant_models.json: expected an object, got null"
  config_copy; set_json "$TMP/cfg/plant_models.json" 'j["dorp"] = j.pop("drop")'
  run_ct "cfg/plant_models.json: dorp: unknown key 'dorp' (did you mean 'drop'?)"
  config_copy; set_json "$TMP/cfg/plant_models.json" 'j["drop"]["grip_frequency"] = 5'
  run_ct "drop.grip_frequency: unknown key 'grip_frequency' (did you mean 'grip_frequency_hz'?)"
  config_copy; set_json "$TMP/cfg/plant_models.json" 'j["analytic_plug"]["friction"] = 1e20'
  run_ct "cfg/plant_models.json: analytic_plug.friction: expected a number in [0.05, 2] (needle-plug coefficient), got 1e+20"
  config_copy; set_json "$TMP/cfg/plant_models.json" 'j["drop"]["grip_frequency_hz"] = 0'
  run_ct "cfg/plant_models.json: drop.grip_frequency_hz: expected a number in [0.5, 50] (Hz), got 0"
  config_copy; set_json "$TMP/cfg/plant_models.json" 'j["seedlings"]["empty_fraction"] = -0.5'
  run_ct "seedlings.empty_fraction: expected a number in [0, 1], got -0.5"
  # symbols.json: unknown top-level keys are named.
  config_copy; set_json "$TMP/cfg/symbols.json" 'j["symbol"] = []'
  run_ct "cfg/symbols.json: symbol: unknown key 'symbol' (did you mean 'symbols'?)"
  # A number JSON cannot hold, and a folder where a file should be.
  config_copy; sed -i 's/"friction": 0.52/"friction": 1e999/' "$TMP/cfg/plant_models.json"
  run_ct "cfg/plant_models.json: number overflow parsing '1e999'"
  config_copy; rm "$TMP/cfg/plant_models.json"; mkdir "$TMP/cfg/plant_models.json"
  run_ct "cfg/plant_models.json: is a directory, not a file"
  config_copy; rm "$TMP/cfg/machine.json"; mkdir "$TMP/cfg/machine.json"
  run_ct "cfg/machine.json: is a directory, not a file"
  expect 2 "$TMP: is a directory, not a file" "$B" cycletest --recipe "$TMP" --rates 24 --trays 1 --no-progress
  expect 2 "nothing.json: cannot open file" "$B" cycletest --recipe "$TMP/nothing.json" --rates 24 --no-progress
  expect 2 "rowfeed: README.md: is not a folder (the configuration folder)" "$B" cycletest --config-dir README.md
  expect 2 "rowfeed: $TMP/nowhere: no such configuration folder" "$B" run --config-dir "$TMP/nowhere"
  echo '[]' >"$TMP/from.json"
  expect 2 "plot traymap: $TMP/from.json: not a \`cycletest --json\` file" \
    "$B" plot --kind traymap --from "$TMP/from.json" --out "$TMP/x.svg"
  config_copy; printf '{"scan_period_ms": 1, "watchdog_ms": 150, "scan_period_ms": 2}\n' >"$TMP/cfg/plc.json"
  run_ct "cfg/plc.json: key 'scan_period_ms' appears twice in one object"
  config_copy; printf '{"scan_period_ms": 1, "watchdog": 150}\n' >"$TMP/cfg/plc.json"
  run_ct "cfg/plc.json: watchdog: unknown key 'watchdog' (did you mean 'watchdog_ms'?)"
  ;;
recipe)
  # Every required recipe key present, and the geometry fits the plant's tray.
  rec() { cp "$SRC/config/recipes/tray72.json" "$TMP/r.json"; set_json "$TMP/r.json" "$1"; }
  run_rec() { expect 2 "$1" "$B" cycletest --recipe "$TMP/r.json" --rates 24 --trays 1 --no-progress; }
  rec 'del j["tray_pitch_mm"]'; run_rec "r.json: tray_pitch_mm: missing"
  rec 'del j["horizontal"]["accel_mm_s2"]'; run_rec "r.json: horizontal.accel_mm_s2: missing"
  rec 'del j["rate_per_min"]'; run_rec "r.json: rate_per_min: missing"
  rec 'j["claws"] = 16'; run_rec "r.json: claws: 16 claws, but the 72-cell tray has 6 columns (one claw a column)"
  rec 'j["claws"] = 1'; run_rec "r.json: claws: 1 claws, but the 72-cell tray has 6 columns"
  rec 'j["rows"] = 64'; run_rec "r.json: rows: 64 rows, but the 72-cell tray has 12"
  rec 'j["tray_pitch_mm"] = 50'; run_rec "r.json: tray_pitch_mm: 50 mm puts the outermost claw 35 mm off its cell"
  rec 'j["tray_cells"] = 105'; run_rec "r.json: tray_cells: the recipe is for 105-cell trays, the run for 72-cell trays"
  rec 'j["claw"] = 6'; run_rec "r.json: claw: unknown key 'claw' (did you mean 'claws'?)"
  # The recipe a trace and the stepper use is checked the same way.
  config_copy; set_json "$TMP/cfg/recipes/tray72.json" 'j["claws"] = 5'
  expect 2 "cfg/recipes/tray72.json: claws: 5 claws" "$B" trace --config-dir "$TMP/cfg" --vcd "$TMP/t.vcd"
  printf 'time\n' | expect 2 "cfg/recipes/tray72.json: claws: 5 claws" "$B" step --config-dir "$TMP/cfg"
  # Optional keys may be left out (documented in sequences/recipe.hpp).
  rec 'del j["name"]; del j["grip_dwell_s"]; del j["move_supervision_s"]'
  (cd "$SRC" && "$B" cycletest --recipe "$TMP/r.json" --rates 24 --trays 1 --no-progress >/dev/null 2>"$TMP/err") ||
    fail "a recipe without its optional keys was refused: $(cat "$TMP/err")"
  ;;
stepper)
  # --script: a folder, a missing file, and a bad command (the run exits 2 naming the line).
  expect 2 "--script $TMP: is a directory, not a file" "$B" step --script "$TMP"
  expect 2 "--script $TMP/none.txt: cannot open file" "$B" step --script "$TMP/none.txt"
  bad_cmd() {  # COMMAND MESSAGE: the command on line 2 of a script is refused
    printf 'time\n%s\ntime\n' "$1" >"$TMP/s.txt"
    expect 2 "s.txt:2: $2" "$B" step --script "$TMP/s.txt"
    grep -q "^> time" "$TMP/out" || fail "the script's first command did not run"
    [ "$(grep -c '^> time' "$TMP/out")" -eq 1 ] || fail "the script ran on after the refused line 2"
  }
  bad_cmd "run for 1e20s" "run for: '1e20s' is not a time from 1 us to 1e+06 s"
  bad_cmd "run for nans" "run for: 'nans' is not a time"
  bad_cmd "run for 1e-9s" "run for: '1e-9s' is not a time from 1 us"
  bad_cmd "scan 99999999999999999999" "scan: N must be a whole number from 1 to 100000000, not '99999999999999999999'"
  bad_cmd "scan -3" "scan: N must be a whole number from 1 to 100000000, not '-3'"
  bad_cmd "scan 2.5" "scan: N must be a whole number"
  bad_cmd "run 1e9 cycles" "run: N cycles, to STEP or for T expected"
  bad_cmd "force I_ROD_EXT 2" "force: I_ROD_EXTENDED is a bit: 0 or 1 (true/false, on/off), not 2"
  bad_cmd "force I_ROD_EXT nan" "force: 'nan' is not a value"
  bad_cmd "write AI_ROD_MM inf" "write: 'inf' is not a value"
  bad_cmd "jog horizontal nan" "jog: 'nan' is not a distance in mm"
  bad_cmd "break when AI_ROD_MM > nan" "break when: 'nan' is not a value"
  bad_cmd "break when I_H_HOME==2" "break when: I_H_HOME is a bit: 0 or 1 (true/false, on/off), not 2"
  bad_cmd "frobnicate" "unknown command 'frobnicate'"
  bad_cmd "estop now" "estop: 'estop' presses it, 'estop release' lets go"
  bad_cmd "delete -1" "delete: one breakpoint number expected"
  # A pipe is a script too: "stdin:LINE".
  printf 'time\nscan x\n' | expect 2 "stdin:2: scan: N must be a whole number" "$B" step
  # A good script still exits 0.
  printf 'start\nscan 10\ntime\nquit\n' >"$TMP/ok.txt"
  (cd "$SRC" && "$B" step --script "$TMP/ok.txt" >"$TMP/out" 2>"$TMP/err") || fail "a good script failed: $(cat "$TMP/err")"
  grep -q "time 0.010 s, 11 scans" "$TMP/out" || fail "the good script's output: $(cat "$TMP/out")"
  ;;
writes)
  # A failed write exits 4 with one line; nothing says "wrote".
  expect 4 "/dev/full: cannot write: write: No space left on device" \
    "$B" cycletest --rates 24 --trays 1 --no-progress --json /dev/full
  expect 4 "/dev/full: cannot write" "$B" trace --rows 1 --vcd /dev/full
  expect 4 "/dev/full: cannot write" "$B" trace --rows 1 --csv /dev/full
  expect 4 "/dev/full: cannot write" "$B" plot --kind needle --out /dev/full
  grep -q wrote "$TMP/out" && fail "plot said 'wrote' after a failed write"
  expect 4 "/dev/full: cannot write" "$B" run --program feeder --score-out /dev/full
  expect 4 "/dev/full: cannot write" "$B" cycletest --rates 24 --trays 1 --no-progress --picks /dev/full
  # The printed table is an output too.
  expect 4 "rowfeed: stdout: cannot write: No space left on device" \
    bash -c '"$0" cycletest --rates 24 --trays 1 --no-progress >/dev/full' "$B"
  # A folder that is not there is found before the run, not after it.
  expect 4 "$TMP/no/dir/s.json: cannot write: cannot create a temporary file in $TMP/no/dir" \
    "$B" plant-server --listen 127.0.0.1:0 --score-out "$TMP/no/dir/s.json"
  expect 4 "$TMP/no/x.json: cannot write" "$B" cycletest --rates 24 --trays 1 --no-progress --json "$TMP/no/x.json"
  [ -n "$(grep -l . "$TMP/out" 2>/dev/null)" ] && fail "a cycle test ran although its --json could not be written"
  expect 4 "$TMP/no/p.jsonl: cannot write" "$B" cycletest --rates 24 --trays 1 --no-progress --picks "$TMP/no/p.jsonl"
  expect 4 "$TMP/no/d.json: cannot write" "$B" dem --depth 34 --clamp-start 4 --json "$TMP/no/d.json"
  expect 4 "$TMP: cannot write: it is a folder" "$B" trace --rows 1 --vcd "$TMP"
  # plant-server writes its score atomically at exit.
  PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  echo "old" >"$TMP/s.json"
  "$B" plant-server --listen "127.0.0.1:$PORT" --score-out "$TMP/s.json" >"$TMP/srv.log" 2>&1 &
  SRV=$!; PIDS+=("$SRV")
  for _ in $(seq 200); do grep -q listening "$TMP/srv.log" && break; sleep 0.05; done
  kill -TERM "$SRV"; wait "$SRV"; rc=$?
  [ "$rc" -eq 0 ] || fail "plant-server exited $rc after SIGTERM: $(cat "$TMP/srv.log")"
  python3 -c "import json,sys; json.load(open('$TMP/s.json'))['score']" || fail "the score file is not whole JSON"
  ls -a "$TMP" | grep -q '\.tmp\.' && fail "a temporary file was left behind: $(ls -a "$TMP")"
  ;;
atomic)
  # Streamed outputs go to a temporary file and are renamed when complete: a run killed
  # mid-way leaves the previous file whole.
  (cd "$SRC" && "$B" trace --rows 2 --vcd "$TMP/t.vcd" >/dev/null) || fail "trace --vcd failed"
  cp "$TMP/t.vcd" "$TMP/t.before"
  grep -q '^\$enddefinitions' "$TMP/t.vcd" || fail "the first VCD is not whole"
  (cd "$SRC" && exec "$B" trace --trays 100 --vcd "$TMP/t.vcd" >/dev/null) &
  TR=$!; PIDS+=("$TR")
  for _ in $(seq 100); do ls -a "$TMP" | grep -q '^\.t\.vcd\.tmp\.' && break; sleep 0.05; done
  sleep 0.5
  kill -9 "$TR"; wait "$TR" 2>/dev/null
  cmp -s "$TMP/t.vcd" "$TMP/t.before" || fail "a trace killed mid-run changed the previous VCD"
  # The same for the picks of a cycle test.
  (cd "$SRC" && "$B" cycletest --rates 24 --trays 1 --no-progress --picks "$TMP/p.jsonl" >/dev/null) || fail "--picks failed"
  n=$(wc -l <"$TMP/p.jsonl"); [ "$n" -ge 60 ] || fail "--picks wrote $n lines, not one a seedling"
  tail -1 "$TMP/p.jsonl" | python3 -c 'import json,sys; json.load(sys.stdin)' || fail "the last pick is not whole JSON"
  cp "$TMP/p.jsonl" "$TMP/p.before"
  (cd "$SRC" && exec "$B" cycletest --rates 16,20,24 --trays 100 --no-progress --picks "$TMP/p.jsonl" >/dev/null) &
  CT=$!; PIDS+=("$CT")
  sleep 1.5
  kill -9 "$CT"; wait "$CT" 2>/dev/null
  cmp -s "$TMP/p.jsonl" "$TMP/p.before" || fail "a cycle test killed mid-run changed the previous picks file"
  # An output that fails leaves every output of the run as it was, and no temporary file.
  rm -f "$TMP"/.t.vcd.tmp.* "$TMP"/.p.jsonl.tmp.*
  expect 4 "/dev/full: cannot write" "$B" trace --rows 1 --vcd "$TMP/t.vcd" --csv /dev/full
  cmp -s "$TMP/t.vcd" "$TMP/t.before" || fail "a failed trace changed the previous VCD"
  ls -a "$TMP" | grep -q '\.tmp\.' && fail "a temporary file was left behind: $(ls -a "$TMP")"
  ;;
*) echo "unknown group $GROUP"; exit 2;;
esac
[ "$FAILS" -eq 0 ] || { echo "$FAILS failure(s) in $GROUP"; exit 1; }
echo "$GROUP: all refused as they should be"
