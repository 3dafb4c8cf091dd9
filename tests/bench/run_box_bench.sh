#!/usr/bin/env bash
# The paper-scale soft-pad box test's cost (issue 8), exact scheme against the faster one
# (solver.pad_rotational_inertia_scale).
#
#   tests/bench/run_box_bench.sh BED.h5 [BOXDEM]   (default build/service/boxdem; env: REPEATS=3,
#                                                  SLICE_S=200, THREADS=2, SCALE=4, PAD=soft,
#                                                  PRESET=paper (must match the bed),
#                                                  WORK=/tmp/boxdem_box_bench)
#
# BED.h5 is a prepared paper-scale bed (`boxdem prepare`), so that both schemes load the same
# stones. Each repeat runs, interleaved, the exact and the scaled scheme for SLICE_S wall seconds
# each (a SIGTERM then writes a checkpoint and stops the run), and reads how far in simulated time
# it got from its last progress line. Printed per
# run: simulated seconds reached, wall seconds per simulated second and the 15-cycle projection
# (5.1 s simulated: 0.1 s of seating and 15 cycles at 3 Hz); then medians and the ratio of the
# medians, with `uptime` logged at each run (the machine is shared and noisy, so only ratios
# within one invocation mean much). A slice covers the seating and the first part of cycle 1,
# where the bed moves most: a whole cycle costs somewhat more per simulated second.
set -euo pipefail
BED=${1:?usage: run_box_bench.sh BED.h5 [BOXDEM]}
BOXDEM=${2:-build/service/boxdem}
REPEATS=${REPEATS:-3}
SLICE_S=${SLICE_S:-200}
THREADS=${THREADS:-2}
SCALE=${SCALE:-4}
PAD=${PAD:-soft}
PRESET=${PRESET:-paper}
WORK=${WORK:-/tmp/boxdem_box_bench}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$WORK"
BED=$(realpath "$BED")
BOXDEM=$(realpath "$BOXDEM")

printf '{"preset":"%s","seed":1,"pad":"%s","cycles":15}\n' "$PRESET" "$PAD" > "$WORK/exact.json"
printf '{"preset":"%s","seed":1,"pad":"%s","cycles":15,"solver":{"pad_rotational_inertia_scale":%s}}\n' \
  "$PRESET" "$PAD" "$SCALE" > "$WORK/scaled.json"

declare -A REACHED
for r in $(seq 1 "$REPEATS"); do
  for scheme in exact scaled; do
    out="$WORK/$scheme.$r"
    rm -f "$out.h5" "$out.h5.ckpt"
    echo "repeat $r $scheme: $(uptime)"
    set +e
    timeout -s TERM "$SLICE_S" "$BOXDEM" run "$WORK/$scheme.json" -o "$out.h5" --sample "$BED" \
      --threads "$THREADS" > "$out.out" 2> "$out.err"
    set -e
    # The last progress line: "loading   cycle  1/15  t   0.120 s  dt ...": t counts from the
    # start of cyclic loading, so seating (0.1 s) shows negative times.
    last=$(tr '\r' '\n' < "$out.err" | grep -E '^(seating|loading) ' | tail -1)
    t=$(awk '{for (i = 1; i < NF; ++i) if ($i == "t") print $(i + 1)}' <<< "$last")
    sim=$(awk -v t="$t" 'BEGIN { printf "%.4f", 0.1 + t }')
    REACHED[$scheme.$r]=$sim
    awk -v s="$sim" -v w="$SLICE_S" -v n="$scheme" -v r="$r" 'BEGIN {
      printf "  %s repeat %d: %.4f s simulated in %d s: %.0f s per simulated s, 15 cycles %.2f h\n",
             n, r, s, w, w / s, 5.1 * w / s / 3600 }'
  done
done

median() { sort -g | awk '{a[NR] = $1} END { print (NR % 2 ? a[(NR + 1) / 2] : 0.5 * (a[NR / 2] + a[NR / 2 + 1])) }'; }
for scheme in exact scaled; do
  m=$(for r in $(seq 1 "$REPEATS"); do echo "${REACHED[$scheme.$r]}"; done | median)
  REACHED[$scheme]=$m
  awk -v s="$m" -v w="$SLICE_S" -v n="$scheme" -v th="$THREADS" 'BEGIN {
    printf "%s (median, %d threads): %.4f s simulated per %d s: %.0f s per simulated s, 15 cycles %.2f h\n",
           n, th, s, w, w / s, 5.1 * w / s / 3600 }'
done
awk -v a="${REACHED[exact]}" -v b="${REACHED[scaled]}" 'BEGIN {
  printf "scaled / exact simulated time per wall second: %.2fx\n", b / a }'
