#!/usr/bin/env bash
# The validation campaign of issue 10 (docs/validation.md), end to end:
#   start `boxdem serve` + WORKERS `boxdem worker --threads THREADS`, submit campaign A (pads none/soft/hard x
#   SEEDS_A, then pads none/soft x SEEDS_A2) and campaign B (asperity breakage, pads BREAKAGE_PADS
#   x SEEDS_B) through POST /v1/campaigns,
#   poll until both are finished, download every job's HDF5 result, summary and job record, stop the
#   service, and draw the plots (tools/validation/plots.py -> docs/validation/*.png + numbers.json).
#
# Usage: tools/validation/run_campaign.sh [all|fetch-plot]
#   all         (default) everything above
#   fetch-plot  only download (from a service already running at $B, campaign ids in $OUT/*.id)
#               and plot
# Environment (defaults in brackets):
#   BOXDEM [/tmp/valbin/boxdem; copied from build/service/boxdem if missing]  PORT [8931]
#   DATA [/tmp/valdata]  OUT [/tmp/valresults]  PRESET [tiny]  CYCLES [1]
#   SEEDS_A [1,2,3,4]  SEEDS_A2 [5,6,7] (none/soft only; empty: none)  SEEDS_A3 [5,6] (hard only)  SEEDS_B [1,2,3,4,5,6,7,8]
#   BREAKAGE_PADS [none] ("none soft" adds the soft pad: ~50 min per tiny run on one core)
#   THREADS [1]  WORKERS [1] (workers draining the queue side by side; a job's numbers do not
#   depend on which worker or how many threads ran it)
# The 2026-12-13 run in docs/validation.md used the defaults (CYCLES=1 and no soft pad in B: see
# the note there on why).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
mode=${1:-all}
BOXDEM=${BOXDEM:-/tmp/valbin/boxdem}
PORT=${PORT:-8931}
DATA=${DATA:-/tmp/valdata}
OUT=${OUT:-/tmp/valresults}
PRESET=${PRESET:-tiny}
CYCLES=${CYCLES:-1}
SEEDS_A=${SEEDS_A:-1,2,3,4}
SEEDS_A2=${SEEDS_A2-5,6,7}
SEEDS_A3=${SEEDS_A3-5,6}
SEEDS_B=${SEEDS_B:-1,2,3,4,5,6,7,8}
BREAKAGE_PADS=${BREAKAGE_PADS:-none}
THREADS=${THREADS:-1}
WORKERS=${WORKERS:-1}
B=http://127.0.0.1:$PORT
mkdir -p "$OUT" "$DATA"

if [[ ! -x $BOXDEM ]]; then
  mkdir -p "$(dirname "$BOXDEM")"
  cp "$repo/build/service/boxdem" "$BOXDEM"   # a stable copy: the build dir may be rebuilt
fi

pids=()
stop_service() {
  local p
  for p in "${pids[@]:-}"; do [[ -n $p ]] && kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]:-}"; do [[ -n $p ]] && wait "$p" 2>/dev/null || true; done
}

submit() {  # label body -> appends the campaign id to $OUT/label.id
  local label=$1 body=$2 id
  local resp
  # The key is derived from the body: an edited body is a new campaign, never a 422.
  resp=$(curl --fail-with-body -sS -X POST "$B/v1/campaigns" -H 'Content-Type: application/json' \
         -H "Idempotency-Key: validation-$(printf %s "$body" | sha256sum | cut -c1-32)" -d "$body") ||
    { echo "campaign $label refused: $resp" >&2; return 1; }
  id=$(jq -r .id <<<"$resp")
  echo "$id" >> "$OUT/$label.id"
  echo "campaign $label: $id"
}

wait_for() {  # campaign id
  local c state
  while true; do
    c=$(curl --fail-with-body -sS "$B/v1/campaigns/$1") || { echo "$c" >&2; return 1; }
    state=$(jq -r .state <<<"$c")
    echo "$(date +%T) $1 $state $(jq -c .counts <<<"$c")"
    [[ $state == queued || $state == running ]] || break
    sleep 15
  done
}

fetch() {  # label: every box test of the label's campaigns ($OUT/label.id, one id a line)
           #  -> $OUT/label/<variant>_seed<k>.{h5,summary.json,job.json}
  local label=$1 id dir j v s
  dir=$OUT/$label
  mkdir -p "$dir"
  while read -r id; do
    curl --fail-with-body -sS -o "$dir/campaign_$id.json" "$B/v1/campaigns/$id" ||
      { cat "$dir/campaign_$id.json" >&2; return 1; }
    jq -r '.jobs[] | select(.kind == "box_test" and .state == "succeeded") | "\(.id) \(.variant) \(.seed)"' \
       "$dir/campaign_$id.json" |
    while read -r j v s; do
      for f in job.json:"" summary.json:/summary h5:/result; do  # a problem JSON is shown, never kept
        curl --fail-with-body -sS -o "$dir/${v}_seed$s.${f%%:*}" "$B/v1/jobs/$j${f#*:}" ||
          { cat "$dir/${v}_seed$s.${f%%:*}" >&2; rm -f "$dir/${v}_seed$s.${f%%:*}"; exit 1; }
      done
    done
  done < "$OUT/$label.id"
  echo "fetched $label: $(ls "$dir"/*.h5 | wc -l) results in $dir"
}

if [[ $mode == all ]]; then
  trap stop_service EXIT
  "$BOXDEM" serve --port "$PORT" --data "$DATA" > "$OUT/serve.log" 2>&1 & pids+=($!)
  for _ in $(seq 50); do curl -sf "$B/v1/health" > /dev/null && break; sleep 0.2; done
  for w in $(seq "$WORKERS"); do
    "$BOXDEM" worker --data "$DATA" --threads "$THREADS" > "$OUT/worker$w.log" 2>&1 & pids+=($!)
  done
  rm -f "$OUT/A.id" "$OUT/B.id"
  submit A "{\"name\": \"validation A: pads\", \"base\": {\"preset\": \"$PRESET\", \"cycles\": $CYCLES},
             \"variants\": {\"none\": {\"pad\": \"none\"}, \"soft\": {\"pad\": \"soft\"}, \"hard\": {\"pad\": \"hard\"}},
             \"seeds\": [$SEEDS_A]}"
  [[ -n $SEEDS_A2 ]] && submit A "{\"name\": \"validation A2: pads none/soft\", \"base\": {\"preset\": \"$PRESET\", \"cycles\": $CYCLES},
             \"variants\": {\"none\": {\"pad\": \"none\"}, \"soft\": {\"pad\": \"soft\"}}, \"seeds\": [$SEEDS_A2]}"
  variants=$(for p in $BREAKAGE_PADS; do printf '"%s": {"pad": "%s"},' "$p" "$p"; done)
  submit B "{\"name\": \"validation B: breakage\", \"base\": {\"preset\": \"$PRESET\", \"cycles\": $CYCLES, \"breakage\": \"asperity\"},
             \"variants\": {${variants%,}}, \"seeds\": [$SEEDS_B]}"
  [[ -n $SEEDS_A3 ]] && submit A "{\"name\": \"validation A3: hard pad\", \"base\": {\"preset\": \"$PRESET\", \"cycles\": $CYCLES},
             \"variants\": {\"hard\": {\"pad\": \"hard\"}}, \"seeds\": [$SEEDS_A3]}"
  for id in $(cat "$OUT/A.id" "$OUT/B.id"); do wait_for "$id"; done
fi
fetch A
fetch B
[[ $mode == all ]] && { stop_service; trap - EXIT; }
/usr/bin/python3 "$here/plots.py" "$OUT" "$repo/docs/validation"
