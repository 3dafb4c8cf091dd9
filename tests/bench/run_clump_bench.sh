#!/usr/bin/env bash
# The clump benchmark, boxdem against LAMMPS `fix rigid/small` (issue 8).
#
#   tests/bench/run_clump_bench.sh [BUILD_DIR]     (default build-perf; env: REPEATS=3, STEPS=1000,
#                                                  N=1500, WORK=/tmp/boxdem_clump_bench,
#                                                  SETTLE=6)
#
# One packing of ~1,500 clumps of 41 pebbles (bench_clumps prepare: bubble-pack templates of the
# library's eight ballast stones, sieve sizes 31.5-50 mm, settled once by boxdem until the clumps
# rest in contact, or for at most SETTLE simulated seconds: 6 s, about 13 min on one thread,
# leaves 4,665 pebble contacts, a mean force ratio of 4.5e-2 and a largest speed of 0.2 m/s, the
# wide bed still creeping; 2 s left 2,900 contacts and a ratio of 0.58) is written as a
# scene file; the same bodies (pebble positions and radii, mass, centre of mass, inertia tensor)
# go to LAMMPS as a data file and a rigid/small infile. Each repeat runs, interleaved, boxdem on
# 1 and 2 threads and LAMMPS on 1 and 2 MPI processes; figures are medians of clump-steps per
# second over STEPS steps at dt = 5e-6 s after a 100-step warm-up, with `uptime` logged.
#
# Why LAMMPS and not LIGGGHTS: Debian's LIGGGHTS 3.8 has `fix multisphere`, but its clumps can
# only be created by its own insertion fixes from templates at random places; it cannot be given
# 1,500 prescribed bodies, so the same packing cannot be fed to it. LAMMPS reads them exactly.
#
# Settings, matched as closely as the codes allow:
#   both:   Hertz normal force from E = 70 GPa, nu = 0.25 (same material for walls), Mindlin
#           tangential stiffness 8 G* a with an incremental tangential force capped at mu F_n
#           (LAMMPS `tangential mindlin/force`), mu = 0.5, gravity 9.81, six plane walls,
#           no damping at all (boxdem local damping 0; LAMMPS damping coefficient 0), skin a
#           quarter of the smallest pebble radius, rebuild at half the skin, pairs within a clump
#           excluded.
#   differ: LAMMPS integrates rigid bodies with its Richardson-iterated quaternion scheme and
#           computes each pebble's force with its own effective mass terms (unused without
#           damping); boxdem uses NO_SQUISH splitting. LAMMPS rotates the tangential history by
#           projection; boxdem keeps its magnitude. LAMMPS parallelises by domain decomposition
#           (MPI), boxdem with OpenMP (bit-identical on any thread count).
#
# Waiting: on a shared 2-core machine a thread that spins at a barrier while its partner is
# descheduled burns the partner's core; measured here, libgomp's default (active) wait made
# 2-thread runs 10x slower than 1 thread at load ~10. Both codes therefore wait politely by
# default: boxdem with OMP_WAIT_POLICY=passive, Open MPI with mpi_yield_when_idle. Set
# POLICY=default to measure the libraries' defaults instead.
set -euo pipefail
POLICY=${POLICY:-polite}
if [ "$POLICY" = polite ]; then
  export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
  MPI_POLITE=(--mca mpi_yield_when_idle 1)
else
  MPI_POLITE=()
fi

ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${1:-$ROOT/build-perf}
case "$BUILD" in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
BENCH=$BUILD/tests/bench/bench_clumps
REPEATS=${REPEATS:-3}
STEPS=${STEPS:-1000}
N=${N:-1500}
WORK=${WORK:-/tmp/boxdem_clump_bench}
mkdir -p "$WORK"
LOG=$WORK/log.txt
: > "$LOG"

[ -x "$BENCH" ] || { echo "build bench_clumps first: cmake --build $BUILD --target bench_clumps"; exit 2; }
if ! command -v lmp > /dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
    -o DPkg::Lock::Timeout=600 lammps > "$WORK/apt.log" 2>&1 ||
    { echo "could not install lammps (see $WORK/apt.log)"; exit 2; }
fi

SETTLE=${SETTLE:-6}
# Named by the settling time, so that a packing settled for less is never timed by mistake.
SCENE=$WORK/clumps_${N}_settle$SETTLE.json
if [ ! -s "$SCENE" ]; then
  echo "settling $N clumps with boxdem (once) ..."
  OMP_NUM_THREADS=${PREPARE_THREADS:-2} "$BENCH" prepare "$SCENE" --n "$N" --settle "$SETTLE" \
    2> "$WORK/prepare.log"
fi
tail -1 "$WORK/prepare.log" 2> /dev/null || true
INFO=$("$BENCH" lammps "$SCENE" "$WORK")
echo "$INFO"
NCL=$(echo "$INFO" | sed 's/.*clumps=\([0-9]*\).*/\1/')
LID=$(echo "$INFO" | sed 's/.*lid=\([^ ]*\).*/\1/')
SKIN=$(echo "$INFO" | sed 's/.*skin=\([^ ]*\).*/\1/')
BOX_X=$(echo "$INFO" | sed 's/.*box_x=\([^ ]*\).*/\1/')
BOX_Y=$(echo "$INFO" | sed 's/.*box_y=\([^ ]*\).*/\1/')

GRAN="granular hertz/material 7.0e10 0.0 0.25 tangential mindlin/force NULL 0.0 0.5"
INPUT=$WORK/in.clumps
cat > "$INPUT" << EOF
units si
atom_style hybrid sphere molecular
atom_modify map array
boundary f f f
newton off
comm_modify vel yes cutoff 0.1
read_data $WORK/clumps.data
neighbor $SKIN bin
neigh_modify delay 0 check yes exclude molecule/intra all
pair_style granular
pair_coeff * * hertz/material 7.0e10 0.0 0.25 tangential mindlin/force NULL 0.0 0.5
fix rigid all rigid/small molecule infile $WORK/clumps.bodies
fix grav all gravity 9.81 vector 0.0 0.0 -1.0
fix wx all wall/gran $GRAN xplane 0.0 $BOX_X
fix wy all wall/gran $GRAN yplane 0.0 $BOX_Y
fix wz all wall/gran $GRAN zplane 0.0 $LID
timestep 5e-6
thermo_style custom step atoms
thermo 500
run 100
run $STEPS
EOF

MPIRUN=()
command -v mpirun > /dev/null && MPIRUN=(mpirun --allow-run-as-root --oversubscribe "${MPI_POLITE[@]}" -np 2)

TIMEF=$WORK/time.txt
cpu_rate() { awk -v n="$NCL" -v s="$((STEPS + 100))" '{ printf "%.4e\n", n * s / ($1 + $2) }' "$TIMEF"; }
run_boxdem() {
  local wall
  wall=$(OMP_NUM_THREADS=$1 /usr/bin/time -f "%U %S" -o "$TIMEF" "$BENCH" run "$SCENE" --steps "$STEPS" --threads "$1" --dt 5e-6 |
    tee -a "$LOG" | sed -n 's/.*clump_steps_per_s=\([^ ]*\).*/\1/p')
  echo "$wall $(cpu_rate)"
}
run_lammps() {
  local out=$WORK/lammps_np$1.log wall
  if [ "$1" = 1 ]; then
    (cd "$WORK" && /usr/bin/time -f "%U %S" -o "$TIMEF" lmp -in "$INPUT") > "$out" 2>&1
  else
    (cd "$WORK" && /usr/bin/time -f "%U %S" -o "$TIMEF" "${MPIRUN[@]}" lmp -in "$INPUT") > "$out" 2>&1
  fi
  grep -q "Loop time" "$out" || { echo "LAMMPS failed, see $out" >&2; tail -5 "$out" >&2; exit 1; }
  wall=$(grep "Loop time" "$out" | tail -1 | tee -a "$LOG" |
    awk -v nc="$NCL" '{ for (i = 1; i <= NF; ++i) { if ($i == "of") t = $(i + 1); if ($i == "for") s = $(i + 1) } }
         END { printf "%.4e\n", nc * s / t }')
  echo "$wall $(cpu_rate)"
}

declare -A R C
CONFIGS=(boxdem_1 boxdem_2 lammps_1)
[ ${#MPIRUN[@]} -gt 0 ] && CONFIGS+=(lammps_2)
for rep in $(seq 1 "$REPEATS"); do
  for c in "${CONFIGS[@]}"; do
    load=$(uptime | sed 's/.*load average: //')
    case $c in
      boxdem_*) v=$(run_boxdem "${c#boxdem_}") ;;
      lammps_*) v=$(run_lammps "${c#lammps_}") ;;
    esac
    R[$c]="${R[$c]:-} ${v% *}"
    C[$c]="${C[$c]:-} ${v#* }"
    printf "repeat %d %-9s wall %s clump-steps/s, %s per CPU-s   (load %s)\n" "$rep" "$c" "${v% *}" "${v#* }" "$load" | tee -a "$LOG"
  done
done

median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }
echo
echo "clump benchmark: $NCL clumps of 41 pebbles, $STEPS steps, median of $REPEATS (uptime: $(uptime | sed 's/.*load average: /load /'))"
declare -A M MC
for c in "${CONFIGS[@]}"; do
  M[$c]=$(echo "${R[$c]}" | median)
  MC[$c]=$(echo "${C[$c]}" | median)
  printf "  %-9s wall %.3e clump-steps/s (runs:%s)   per CPU-s %.3e\n" "$c" "${M[$c]}" "${R[$c]}" "${MC[$c]}"
done
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
echo "  boxdem 1 thread / LAMMPS 1 process:    wall $(ratio "${M[boxdem_1]}" "${M[lammps_1]}"), per CPU-s $(ratio "${MC[boxdem_1]}" "${MC[lammps_1]}")"
if [ -n "${M[lammps_2]:-}" ]; then
  echo "  boxdem 2 threads / LAMMPS 2 processes: wall $(ratio "${M[boxdem_2]}" "${M[lammps_2]}")   (target 2)"
fi
