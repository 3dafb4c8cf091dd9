#!/usr/bin/env bash
# The 20k-sphere benchmark, boxdem against LIGGGHTS (issues 2 and 8).
#
#   tests/bench/run_sphere_bench.sh [BUILD_DIR]     (default build-perf; env: REPEATS=3, STEPS=2000,
#                                                   WORK=/tmp/boxdem_sphere_bench, N=20000,
#                                                   SETTLE=0.6)
#
# One packing, settled once by boxdem (bench_spheres prepare, SETTLE simulated seconds: 0.6 s
# gives two contacts per sphere, about 10 min on one thread), is fed to both codes. Each repeat
# runs, interleaved: boxdem on 1 and 2 OpenMP threads, LIGGGHTS on 1 process and on 2 MPI
# processes; the figure is the median over the repeats of sphere-steps per second over STEPS
# steps after a 200-step warm-up (neighbour lists built, contacts established). `uptime` is
# logged with every run because the machine is shared.
#
# Settings, matched as closely as the codes allow:
#   both:     Hertz normal + Mindlin no-slip tangential stiffness with incremental shear history
#             capped at mu F_n, G = 28 GPa (E = 70 GPa), nu = 0.25, mu = 0.5, density 2960,
#             radii 4.75-5.25 mm, six plane walls of the same material, g = 9.81, dt = 1e-6 s,
#             skin 1.1875 mm (a quarter of the smallest radius), rebuild when a particle has moved
#             half the skin.
#   differ:   LIGGGHTS `pair_style gran model hertz tangential history` needs a coefficient of
#             restitution: e = 1 here, i.e. no viscous dashpot, and boxdem runs without local
#             damping (alpha = 0), so neither dissipates except by friction. LIGGGHTS rotates the
#             shear history by projection into the new tangent plane each step; boxdem rotates it
#             into the plane keeping its magnitude (PFC's rule). LIGGGHTS walls are primitive
#             planes; boxdem's are plane facets. LIGGGHTS parallelises by domain decomposition
#             (MPI, newton off as granular pair styles need), boxdem by OpenMP with per-contact
#             force arrays and a fixed-order gather (bit-identical on any thread count).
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
BENCH=$BUILD/tests/bench/bench_spheres
REPEATS=${REPEATS:-3}
STEPS=${STEPS:-2000}
N=${N:-20000}
SETTLE=${SETTLE:-0.6}
WORK=${WORK:-/tmp/boxdem_sphere_bench}
mkdir -p "$WORK"
LOG=$WORK/log.txt
: > "$LOG"

[ -x "$BENCH" ] || { echo "build bench_spheres first: cmake --build $BUILD --target bench_spheres"; exit 2; }
if ! command -v liggghts > /dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
    -o DPkg::Lock::Timeout=600 liggghts > "$WORK/apt.log" 2>&1 ||
    { echo "could not install liggghts (see $WORK/apt.log)"; exit 2; }
fi

PACK=$WORK/spheres_${N}_settle$SETTLE.csv
if [ ! -s "$PACK" ]; then
  echo "settling $N spheres with boxdem (once) ..."
  OMP_NUM_THREADS=${PREPARE_THREADS:-2} "$BENCH" prepare "$PACK" --n "$N" --settle "$SETTLE" 2> "$WORK/prepare.log"
  tail -1 "$WORK/prepare.log"
fi

# LIGGGHTS data file (atom_style granular: id type diameter density x y z) and input.
DATA=$WORK/spheres.data
awk -F, -v n="$(grep -vc '^#' "$PACK")" '
  BEGIN { print "LIGGGHTS data file from boxdem packing\n"; print n " atoms"; print "1 atom types\n";
          print "0 0.3 xlo xhi"; print "0 0.3 ylo yhi"; print "0 0.3 zlo zhi\n"; print "Atoms\n" }
  /^#/ { next }
  { printf "%d 1 %.17g 2960 %.17g %.17g %.17g\n", ++i, 2 * $4, $1, $2, $3 }' "$PACK" > "$DATA"

INPUT=$WORK/in.spheres
cat > "$INPUT" << EOF
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data $DATA
neighbor 0.0011875 bin
neigh_modify delay 0 check yes
hard_particles yes
fix m1 all property/global youngsModulus peratomtype 7.0e10
fix m2 all property/global poissonsRatio peratomtype 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 1 1.0
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
timestep 1e-6
fix grav all gravity 9.81 vector 0.0 0.0 -1.0
fix xlo all wall/gran model hertz tangential history primitive type 1 xplane 0.0
fix xhi all wall/gran model hertz tangential history primitive type 1 xplane 0.3
fix ylo all wall/gran model hertz tangential history primitive type 1 yplane 0.0
fix yhi all wall/gran model hertz tangential history primitive type 1 yplane 0.3
fix zlo all wall/gran model hertz tangential history primitive type 1 zplane 0.0
fix zhi all wall/gran model hertz tangential history primitive type 1 zplane 0.3
fix integr all nve/sphere
thermo_style custom step atoms ke
thermo 1000
run 200
run $STEPS
EOF

MPIRUN=()
if command -v mpirun > /dev/null; then
  MPIRUN=(mpirun --allow-run-as-root --oversubscribe "${MPI_POLITE[@]}" -np 2)
fi

NSPH=$(grep -vc '^#' "$PACK")
TIMEF=$WORK/time.txt
# Each run prints "WALL_RATE CPU_RATE": sphere-steps per second over the timed steps (wall clock),
# and sphere-steps per CPU-second of the whole process (all threads or ranks, setup and warm-up
# included: on a loaded machine the CPU figure is the steadier one; with 2 threads or ranks it
# also counts the time spent waiting at barriers, so compare 2-way runs on the wall figure).
cpu_rate() { awk -v n="$NSPH" -v s="$((STEPS + 200))" '{ printf "%.4e\n", n * s / ($1 + $2) }' "$TIMEF"; }
run_boxdem() {  # threads
  local wall
  wall=$(OMP_NUM_THREADS=$1 /usr/bin/time -f "%U %S" -o "$TIMEF" "$BENCH" run "$PACK" --steps "$STEPS" --threads "$1" |
    tee -a "$LOG" | sed -n 's/.*sphere_steps_per_s=\([^ ]*\).*/\1/p')
  echo "$wall $(cpu_rate)"
}
run_liggghts() {  # processes; the wall rate from the timed run's "Loop time"
  local out=$WORK/liggghts_np$1.log wall
  if [ "$1" = 1 ]; then
    (cd "$WORK" && /usr/bin/time -f "%U %S" -o "$TIMEF" liggghts -in "$INPUT") > "$out" 2>&1
  else
    (cd "$WORK" && /usr/bin/time -f "%U %S" -o "$TIMEF" "${MPIRUN[@]}" liggghts -in "$INPUT") > "$out" 2>&1
  fi
  wall=$(grep "Loop time" "$out" | tail -1 | tee -a "$LOG" |
    awk '{ for (i = 1; i <= NF; ++i) { if ($i == "of") t = $(i + 1); if ($i == "with") n = $(i + 1); if ($i == "for") s = $(i + 1) } }
         END { printf "%.4e\n", n * s / t }')
  echo "$wall $(cpu_rate)"
}

declare -A R C
CONFIGS=(boxdem_1 boxdem_2 liggghts_1)
[ ${#MPIRUN[@]} -gt 0 ] && CONFIGS+=(liggghts_2)
for rep in $(seq 1 "$REPEATS"); do
  for c in "${CONFIGS[@]}"; do
    load=$(uptime | sed 's/.*load average: //')
    case $c in
      boxdem_*) v=$(run_boxdem "${c#boxdem_}") ;;
      liggghts_*) v=$(run_liggghts "${c#liggghts_}") ;;
    esac
    R[$c]="${R[$c]:-} ${v% *}"
    C[$c]="${C[$c]:-} ${v#* }"
    printf "repeat %d %-11s wall %s sphere-steps/s, %s per CPU-s   (load %s)\n" "$rep" "$c" "${v% *}" "${v#* }" "$load" | tee -a "$LOG"
  done
done

median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }
echo
echo "20k-sphere benchmark: $NSPH spheres, $STEPS steps, median of $REPEATS (uptime: $(uptime | sed 's/.*load average: /load /'))"
declare -A M MC
for c in "${CONFIGS[@]}"; do
  M[$c]=$(echo "${R[$c]}" | median)
  MC[$c]=$(echo "${C[$c]}" | median)
  printf "  %-11s wall %.3e sphere-steps/s (runs:%s)   per CPU-s %.3e\n" "$c" "${M[$c]}" "${R[$c]}" "${MC[$c]}"
done
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
echo "  boxdem 1 thread / LIGGGHTS 1 process:    wall $(ratio "${M[boxdem_1]}" "${M[liggghts_1]}"), per CPU-s $(ratio "${MC[boxdem_1]}" "${MC[liggghts_1]}")"
if [ -n "${M[liggghts_2]:-}" ]; then
  echo "  boxdem 2 threads / LIGGGHTS 2 processes: wall $(ratio "${M[boxdem_2]}" "${M[liggghts_2]}")   (milestone 1.5, target 2)"
else
  echo "  no mpirun: LIGGGHTS ran on 1 process only"
fi
