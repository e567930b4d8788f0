#!/usr/bin/env python3
"""Usage: crash_resume.py ROWFEED sim|modbus. Issue #18: a production run (run --retain) killed
with SIGKILL at 20 moments drawn from a seeded generator (the push rod's strokes, mid-row, the
tray change, homing, inside a commit), restarted each time, then run to its end. The log is
read here with Python's own sqlite3, not with rowfeed's reader:
- every cell of both trays is in the log exactly once, and the empty ones are the cells an
  uninterrupted run of the same world finds empty (every seedling present, once);
- the totals per fate equal the counters; no record number is missing;
- both trays are done: rows done + rows given up = 24, and the rows given up are those logged
  as interrupted;
- the file records one controller start per run (1 cold, 20 warm).
`modbus`: the machine is `rowfeed plant-server --lockstep`, which keeps it while only the
client is killed and restarted."""
import os
import random
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time

BIN, MODE = sys.argv[1], sys.argv[2]
KILLS = 20
signal.signal(signal.SIGALRM, lambda *_: fail("no progress within 900 s"))
signal.alarm(900)


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


tmp = tempfile.mkdtemp()
db = os.path.join(tmp, "run.db")
server = None
args = ["run", "--program", "feeder", "--trays", "2", "--seed", "5", "--max-time", "900"]
if MODE == "modbus":
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    endpoint = "127.0.0.1:%d" % s.getsockname()[1]
    s.close()
    log = open(os.path.join(tmp, "server.log"), "w")
    server = subprocess.Popen([BIN, "plant-server", "--listen", endpoint, "--tray", "72", "--lockstep"],
                              stdout=log, stderr=subprocess.STDOUT)
    args += ["--hal", "modbus", "--endpoint", endpoint]
    for _ in range(200):
        if "listening" in open(os.path.join(tmp, "server.log")).read():
            break
        time.sleep(0.05)
    else:
        fail("the plant-server did not start")


def run(extra, db_path=db):
    p = subprocess.run([BIN] + args + ["--retain", db_path] + extra, capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def retained(path=db):
    con = sqlite3.connect(path)
    image = con.execute("SELECT image FROM retained").fetchone()[0]
    con.close()
    return dict(line.split("=", 1) for line in image.splitlines() if not line.startswith("recipe="))


try:
    # The world's empty cells, from a run never killed (sim: the same world; the server's is
    # rebuilt by the cold start, as the killed run's is).
    ref = os.path.join(tmp, "ref.db")
    rc, out = run(["--cold"], ref)
    if rc != 0:
        fail("the uninterrupted run: exit %d\n%s" % (rc, out))
    con = sqlite3.connect(ref)
    empty_ref = set(con.execute("SELECT tray, row, col FROM seedlings WHERE fate = 'empty'"))
    con.close()

    rng = random.Random(20261215)
    # Steps of a row and how long each lasts at the recipe's 24/min (a cycle test's step times),
    # less a margin: a moment inside them.
    mid_row = [("TO_ROW", 0.35), ("LOWER", 0.15), ("HOLD", 0.03), ("RISE", 0.15), ("RETURN", 0.45),
               ("LOWER_DROP", 0.12), ("DROP_DWELL", 0.03), ("GATHER", 0.12)]
    plan = []
    for k in range(KILLS):
        if k in (6, 7):
            plan.append("TRAY_CHANGE:%.3f" % rng.uniform(0.05, 0.25))  # the change, and its resumption
        elif k % 5 == 1:
            plan.append("GRIP:%.3f" % rng.uniform(0.0, 0.17))  # the push rod's stroke into the plugs
        elif k % 5 == 2:
            plan.append("RELEASE:%.3f" % rng.uniform(0.0, 0.18))  # ... and out of them over the cups
        elif k % 5 == 3:
            plan.append("commit:%d" % rng.randint(1, 6))  # inside a transaction, before COMMIT
        elif k == 10:
            plan.append("HORIZONTAL_CAM:%.3f" % rng.uniform(0.0, 0.3))  # while homing after a restart
        else:
            step, longest = rng.choice(mid_row)
            plan.append("%s:%.3f" % (step, rng.uniform(0.0, longest)))
    first = True
    for k, spec in enumerate(plan):
        rc, out = run(["--crash-at", spec] + (["--cold"] if first else []))
        first = False
        if rc != -signal.SIGKILL:
            fail("kill %d (%s): exit %d, not killed\n%s" % (k + 1, spec, rc, out))
        print("kill %2d at %-22s rows done %s, given up %s, tray change %s" %
              (k + 1, spec, *(retained()[key] for key in ("rows_done", "rows_interrupted", "tray_changes"))))
    rc, out = run([])
    if rc != 0:
        fail("the last run: exit %d\n%s" % (rc, out))
    print(out.strip())

    con = sqlite3.connect(db)
    cells = list(con.execute("SELECT tray, row, col, fate, row_end FROM seedlings ORDER BY seq"))
    keys = [(t, r, c) for t, r, c, _, _ in cells]
    want = {(t, r, c) for t in range(2) for r in range(12) for c in range(6)}
    if len(keys) != len(set(keys)):
        fail("a cell is in the log twice")
    if set(keys) != want:
        fail("cells missing from the log: %s" % sorted(want - set(keys))[:10])
    empty = {(t, r, c) for t, r, c, f, _ in cells if f == "empty"}
    if empty != empty_ref:
        fail("empty cells %s, the uninterrupted run's %s" % (sorted(empty), sorted(empty_ref)))
    totals = dict(con.execute("SELECT fate, COUNT(*) FROM seedlings GROUP BY fate"))
    counters = dict(con.execute("SELECT fate, n FROM counters"))
    if totals != counters:
        fail("totals per fate %s, counters %s" % (totals, counters))
    for table in ("seedlings", "alarms"):
        seqs = [s for (s,) in con.execute("SELECT seq FROM %s ORDER BY seq" % table)]
        if seqs != list(range(1, len(seqs) + 1)):
            fail("%s: record numbers with a gap" % table)
    starts = list(con.execute("SELECT start FROM segments ORDER BY segment"))
    if [s for (s,) in starts] != ["cold"] + ["warm"] * KILLS:
        fail("controller starts %s" % starts)
    r = retained()
    given_up = int(r["rows_interrupted"])
    if r["tray"] != "2" or int(r["rows_done"]) + given_up != 24:
        fail("retained at the end: %s" % r)
    logged = {(t, rw) for t, rw, _, _, e in [(c[0], c[1], c[2], c[3], c[4]) for c in cells] if e == "interrupted"}
    if len(logged) != given_up:
        fail("%d rows given up, %d logged as interrupted" % (given_up, len(logged)))
    if int(r["tray_changes"]) != 1:
        fail("tray changes %s" % r["tray_changes"])
    present = sum(n for f, n in totals.items() if f != "empty")
    print("crash_resume %s: %d kills; %d cells logged once each, %d seedlings present; %d rows done, %d given up; "
          "fates %s" % (MODE, KILLS, len(keys), present, int(r["rows_done"]), given_up, totals))
finally:
    if server:
        server.terminate()
        server.wait()
