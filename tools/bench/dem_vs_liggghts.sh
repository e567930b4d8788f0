#!/usr/bin/env bash
# RowFeed's DEM vs LIGGGHTS 3.8 (Debian package `liggghts`) on the same problem, same session:
# one 72-cell plug-tray cell (inverted frustum 18.5 / 42 mm, 44 mm deep), ~11,600 spheres of
# radius uniform 0.5-1.0 mm, HU et al. 2022 Table 6 particle (G 1.597 MPa, nu 0.246, 793.85 kg/m^3),
# hertz + history + sjkr (2e4 J/m^3) + cdt (0.05), e 0.2 / mu 0.65 particle-particle,
# e 0.4 / mu 0.441 particle-wall, dt = 2e-6 s, skin 0.2 mm; the settled plug resting in the cell.
# (The same problem as /work/shared/bench/dem-peers, with its own input deck written here.)
#
# Usage: tools/bench/dem_vs_liggghts.sh [path/to/rowfeed]     (default: build/tools/rowfeed)
# Env: OUT [./dem-vs-liggghts-out]  NSTEPS [20000]  NWARM [2000]  DT [2.0e-6]  REPEATS [1]
# Last line: machine-readable key=value pairs.  Slow (tens of minutes on 2 cores): both tools
# fill and settle the plug first; both settled plugs are cached in OUT for the next run.
set -euo pipefail
ROWFEED="${1:-build/tools/rowfeed}"
OUT="${OUT:-$PWD/dem-vs-liggghts-out}"
NSTEPS="${NSTEPS:-20000}"
NWARM="${NWARM:-2000}"
DT="${DT:-2.0e-6}"
REPEATS="${REPEATS:-1}"
export OMP_NUM_THREADS=1
log() { printf '[%s] %s\n' "$(date +%H:%M:%S)" "$*"; }

[ -x "$ROWFEED" ] || { echo "dem_vs_liggghts: no rowfeed binary at $ROWFEED" >&2; exit 1; }
ROWFEED="$(cd "$(dirname "$ROWFEED")" && pwd)/$(basename "$ROWFEED")"
if ! command -v liggghts >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  log "installing liggghts (apt-get)"
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y liggghts python3
fi
mkdir -p "$OUT"; cd "$OUT"

# ---- geometry and initial lattice -------------------------------------------------
python3 - <<'PY'
import random
def stl(name, quads):
    with open(name, "w") as f:
        f.write("solid cell\n")
        for q in quads:
            for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3])):
                f.write(" facet normal 0 0 0\n  outer loop\n")
                for p in tri: f.write("   vertex %.6f %.6f %.6f\n" % p)
                f.write("  endloop\n endfacet\n")
        f.write("endsolid cell\n")
def frustum(b, t, h):  # mm; floor + four sides
    B = [(-b, -b, 0), (b, -b, 0), (b, b, 0), (-b, b, 0)]
    T = [(-t, -t, h), (t, -t, h), (t, t, h), (-t, t, h)]
    q = [B]
    for k in range(4): q.append((B[k], B[(k + 1) % 4], T[(k + 1) % 4], T[k]))
    return q
slope = (21.0 - 9.25) / 44.0
stl("cell.stl", frustum(9.25, 21.0, 44.0))
stl("fill.stl", frustum(9.25, 9.25 + slope * 70.0, 70.0))
random.seed(20261213)
rmax, n_target = 1.0e-3, 14712
s = 2.0 * rmax * 1.02
atoms, z = [], rmax * 1.05
while len(atoms) < n_target:
    half = 9.25e-3 + slope * (z - rmax) - 1.2 * rmax
    n = max(1, int(2 * half / s) + 1)
    x0 = -0.5 * (n - 1) * s
    for iy in range(n):
        for ix in range(n):
            if len(atoms) < n_target:
                r = 0.5e-3 + 0.5e-3 * random.random()
                atoms.append((x0 + ix * s, x0 + iy * s, z, r))
    z += s
with open("init.data", "w") as f:
    f.write("rowfeed dem_vs_liggghts initial lattice\n\n%d atoms\n2 atom types\n\n" % len(atoms))
    f.write("-0.03 0.03 xlo xhi\n-0.03 0.03 ylo yhi\n-0.001 %.4f zlo zhi\n\nAtoms\n\n" % (z + 0.01))
    for k, (x, y, zz, r) in enumerate(atoms, 1):
        f.write("%d 1 %.6e 793.85 %.6e %.6e %.6e\n" % (k, 2 * r, x, y, zz))
PY

cat > materials.liggghts <<'EOF2'
soft_particles yes
hard_particles yes
fix m1 all property/global youngsModulus peratomtype 3.98e6 3.3e9
fix m2 all property/global poissonsRatio peratomtype 0.246 0.35
fix m3 all property/global coefficientRestitution peratomtypepair 2 0.2 0.4 0.4 0.4
fix m4 all property/global coefficientFriction peratomtypepair 2 0.65 0.441 0.441 0.441
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 0.05 0.05 0.05 0.05
fix m6 all property/global cohesionEnergyDensity peratomtypepair 2 2.0e4 0.0 0.0 0.0
pair_style gran model hertz tangential history cohesion sjkr rolling_friction cdt
pair_coeff * *
EOF2
common='atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si'
cat > in.settle <<EOF2
$common
read_data init.data
neighbor 0.0002 bin
neigh_modify delay 0
include materials.liggghts
timestep 5.0e-6
fix grav all gravity 9.81 vector 0.0 0.0 -1.0
fix funnel all mesh/surface file fill.stl type 2 scale 0.001
fix wall all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 1 meshes funnel
fix integr all nve/sphere
thermo 5000
run 25000
variable ptop atom z+(3.0*mass/(4.0*PI*793.85))^(1.0/3.0)
variable over atom v_ptop>0.044
group over variable over
delete_atoms group over
unfix wall
unfix funnel
fix cell all mesh/surface file cell.stl type 2 scale 0.001
fix wall all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 1 meshes cell
run 5000
write_data settled.data
EOF2
cat > in.bench <<EOF2
$common
read_data settled.data
neighbor 0.0002 bin
neigh_modify delay 0
include materials.liggghts
timestep ${DT}
fix grav all gravity 9.81 vector 0.0 0.0 -1.0
fix cell all mesh/surface file cell.stl type 2 scale 0.001
fix wall all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 1 meshes cell
fix integr all nve/sphere
compute cc all contact/atom
compute zc all reduce ave c_cc
thermo_style custom step atoms ke c_zc cpu
thermo 1000
thermo_modify norm no
run ${NWARM}
run ${NSTEPS}
print "BENCH atoms \$(atoms) contacts_per_particle \$(c_zc)"
EOF2

# ---- LIGGGHTS: settle (untimed, cached) and timed runs -------------------------------
if [ ! -s settled.data ]; then
  log "LIGGGHTS fill + settle (untimed) -> log.settle"
  liggghts -in in.settle -log log.settle -screen screen.settle -nocite
fi
best=""; atoms=""; zc=""
for rep in $(seq 1 "$REPEATS"); do
  liggghts -in in.bench -log "log.bench.$rep" -screen "screen.bench.$rep" -nocite
  loop=$(grep 'Loop time' "log.bench.$rep" | tail -1 | awk '{print $4}')
  atoms=$(grep '^BENCH' "log.bench.$rep" | awk '{print $3}')
  zc=$(grep '^BENCH' "log.bench.$rep" | awk '{print $5}')
  log "LIGGGHTS run $rep: loop $loop s, $atoms atoms, $zc contacts/particle"
  if [ -z "$best" ] || awk -v a="$loop" -v b="$best" 'BEGIN{exit !(a<b)}'; then best=$loop; fi
done
lig_pss=$(awk -v n="$atoms" -v s="$NSTEPS" -v t="$best" 'BEGIN{printf "%.4g", n*s/t}')

# ---- RowFeed: same problem -------------------------------------------------------------
rf_best=""; rf_line=""
for rep in $(seq 1 "$REPEATS"); do
  "$ROWFEED" bench dem --peer-problem --steps "$NSTEPS" --warm "$NWARM" --cache "$OUT" | tee "rowfeed.$rep.txt"
  line=$(tail -1 "rowfeed.$rep.txt")
  pss=$(echo "$line" | tr ' ' '\n' | awk -F= '$1=="particle_steps_per_s"{print $2}')
  if [ -z "$rf_best" ] || awk -v a="$pss" -v b="$rf_best" 'BEGIN{exit !(a>b)}'; then rf_best=$pss; rf_line=$line; fi
done
rf_cpp=$(echo "$rf_line" | tr ' ' '\n' | awk -F= '$1=="contacts_per_particle"{print $2}')
rf_n=$(echo "$rf_line" | tr ' ' '\n' | awk -F= '$1=="particles"{print $2}')
ratio=$(awk -v a="$rf_best" -v b="$lig_pss" 'BEGIN{printf "%.3f", a/b}')
echo "LIGGGHTS 3.8: $atoms particles, $lig_pss particle-steps/s per core, $zc contacts/particle"
echo "RowFeed     : $rf_n particles, $rf_best particle-steps/s per core, $rf_cpp contacts/particle"
echo "ratio RowFeed / LIGGGHTS = $ratio"
echo "liggghts_particle_steps_per_s=$lig_pss liggghts_particles=$atoms liggghts_contacts_per_particle=$zc rowfeed_particle_steps_per_s=$rf_best rowfeed_particles=$rf_n rowfeed_contacts_per_particle=$rf_cpp ratio=$ratio steps=$NSTEPS dt=$DT repeats=$REPEATS"
