#!/usr/bin/env bash
# The README's main command: installs what is missing, builds boxdem (Release, into build/),
# starts the job service and one worker in the background (data in ./boxdem-data), submits a
# `smoke` demo job (a few minutes on 2 cores), follows it (the bed preparation it waits for, then
# the box test), and ends with the per-cycle table, the run's warnings, the downloaded result,
# the web page's address and the command that stops the service.
# Re-running restarts the service on the same data (jobs survive); stop it with
#   kill $(cat boxdem-data/server.pid) $(cat boxdem-data/worker.pid)
# Env: BOXDEM_PORT (8080), BOXDEM_DATA (./boxdem-data), BOXDEM_BUILD (build),
#      BOXDEM_WAIT_S (how long to wait for the demo job; 0 = do not wait; default 3600),
#      OMP_WAIT_POLICY (passive unless set)
set -euo pipefail
cd "$(dirname "$0")/../.."
port=${BOXDEM_PORT:-8080}
data=${BOXDEM_DATA:-$PWD/boxdem-data}
build=${BOXDEM_BUILD:-build}
wait_s=${BOXDEM_WAIT_S:-3600}
base="http://127.0.0.1:$port"

deploy/install-deps.sh
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" --target boxdem
bin="$build/service/boxdem"

mkdir -p "$data"
data=$(cd "$data" && pwd)
stop_cmd="kill \$(cat $data/server.pid) \$(cat $data/worker.pid)"
# A previous run of this script: stop it (SIGTERM lets the worker checkpoint and requeue).
for name in worker server; do
  pidfile="$data/$name.pid"
  if [[ -f "$pidfile" ]] && kill -0 "$(cat "$pidfile")" 2>/dev/null; then
    echo "run.sh: stopping the previous $name (pid $(cat "$pidfile"))"
    kill "$(cat "$pidfile")"
    for _ in $(seq 300); do kill -0 "$(cat "$pidfile")" 2>/dev/null || break; sleep 0.1; done
  fi
  rm -f "$pidfile"
done

# OpenMP threads that spin while they wait make a 2-thread run many times slower on a machine
# whose cores are busy (a smoke bed, load 5-7: 565 s spinning, 14 s waiting passively, 10 s on
# one thread; 2026-12-25). Wait passively unless told otherwise.
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
nohup "$bin" serve --port "$port" --data "$data" >>"$data/server.log" 2>&1 &
echo $! >"$data/server.pid"
for _ in $(seq 100); do curl -sf "$base/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done
if ! curl -sf "$base/v1/health" >/dev/null; then
  echo "run.sh: the server did not come up on $base; see $data/server.log" >&2
  tail -5 "$data/server.log" >&2
  exit 1
fi
nohup "$bin" worker --data "$data" >>"$data/worker.log" 2>&1 &
echo $! >"$data/worker.pid"
echo "run.sh: service on $base (pid $(cat "$data/server.pid")), one worker (pid $(cat "$data/worker.pid"))"
echo "run.sh: data, logs and the SQLite queue are in $data"

# --fail-with-body: an HTTP error exits non-zero and still shows the problem JSON.
if ! job=$(curl --fail-with-body -sS -X POST "$base/v1/jobs" -H 'Content-Type: application/json' \
             -H "Idempotency-Key: run-sh-smoke-$(date +%s)" \
             -d '{"preset": "smoke", "name": "smoke-demo"}'); then
  echo "run.sh: the demo job was refused: $job" >&2
  exit 1
fi
id=$(jq -r .id <<<"$job")
result="$data/$id.h5"
cat <<MSG

Submitted the smoke demo job $id. Follow it with:
  curl --fail-with-body -sS $base/v1/jobs/$id | jq '{state, progress, sample_id}'
  curl --fail-with-body -sS $base/v1/jobs/$id/summary | jq .
  curl --fail-with-body -sS -o $id.h5 $base/v1/jobs/$id/result || { cat $id.h5; rm -f $id.h5; }
  curl --fail-with-body -sS -X POST $base/v1/jobs/$id/cancel | jq '.state // .detail'
  curl --fail-with-body -sS '$base/v1/jobs?limit=10' | jq -c '.jobs[] | {id, kind, state}'
  curl --fail-with-body -sS $base/metrics
The web page: $base/   The API: service/README.md and $base/v1/openapi.json
Stop the service: $stop_cmd

MSG

[[ "$wait_s" == "0" ]] && exit 0
trap 'echo; echo "run.sh: stopped waiting; $id goes on in the service. Stop the service with:"; echo "  $stop_cmd"; exit 130' INT
echo "run.sh: waiting for $id (Ctrl-C stops waiting; the service keeps running)"

# One progress line: state, phase/stage, cycle, percent, ETA rounded (45s, 2m10s, 1h05m).
progress_jq='
def eta: if . == null then "?" else round as $s
  | if $s >= 3600 then "\($s / 3600 | floor)h\(($s % 3600) / 60 | floor | tostring | if length < 2 then "0" + . else . end)m"
    elif $s >= 60 then "\($s / 60 | floor)m\($s % 60 | tostring | if length < 2 then "0" + . else . end)s"
    else "\($s)s" end end;
if .progress == null then "" else .progress as $p
| [($p.phase // "-") + (if $p.stage then " " + $p.stage else "" end),
   (if ($p.cycles_total // 0) > 0 then "cycle \($p.cycle // 0)/\($p.cycles_total)" else empty end),
   "\($p.percent // 0 | floor)%", "eta \($p.eta_s | eta)"] | join(" ") end'
# The line's key: the line without its ETA, the percent in 5 % steps.
key_jq='"\(.state) \(.progress.phase) \(.progress.stage) \(.progress.cycle) \((.progress.percent // 0) / 5 | floor)"'

start=$(date +%s)
last="" last_line="" last_t=0
prep=""
while true; do
  now=$(curl -sf "$base/v1/jobs/$id" || echo '{}')
  state=$(jq -r '.state // "unknown"' <<<"$now")
  key=$(jq -r "$key_jq" <<<"$now")
  line="$state $(jq -r "$progress_jq" <<<"$now")"
  if [[ "$state" == queued ]]; then
    # A box test waits in the queue for the bed it needs: its `sample_id` names the bed, whose
    # preparation is a job of kind `sample` with the same sample_id. Follow that one meanwhile.
    sid=$(jq -r '.sample_id // empty' <<<"$now")
    if [[ -n "$sid" && -z "$prep" ]]; then
      prep=$(curl -sf "$base/v1/jobs?name=sample%20preparation&limit=200" |
               jq -r --arg s "$sid" '[.jobs[] | select(.kind == "sample" and .sample_id == $s)][0].id // empty' || true)
    fi
    if [[ -n "$prep" ]]; then
      p=$(curl -sf "$base/v1/jobs/$prep" || echo '{}')
      pstate=$(jq -r '.state // "unknown"' <<<"$p")
      case "$pstate" in
        succeeded) line="queued, its bed $sid is ready (waiting for the worker)"
                   key="$key bed-ready" ;;
        *) line="queued behind the bed preparation $prep: $pstate $(jq -r "$progress_jq" <<<"$p")"
           key="$key $(jq -r "$key_jq" <<<"$p")" ;;
      esac
    fi
  fi
  # A new line when the state, phase, stage, cycle or 5 % of progress changes, and at most every
  # 30 s otherwise (if its text, the ETA say, has changed).
  if [[ "$key" != "$last" ]] || { (( $(date +%s) - last_t >= 30 )) && [[ "$line" != "$last_line" ]]; }; then
    echo "  $(date +%T) ${line% }"
    last=$key last_line=$line last_t=$(date +%s)
  fi
  case "$state" in
    succeeded) break ;;
    failed|cancelled)
      echo "run.sh: $id $state:" >&2
      jq .error <<<"$now" >&2
      echo "Stop the service: $stop_cmd" >&2
      exit 1 ;;
  esac
  if (( $(date +%s) - start > wait_s )); then
    echo "run.sh: still $state after ${wait_s}s; it keeps running in the background" >&2
    echo "Stop the service: $stop_cmd" >&2
    exit 0
  fi
  sleep 2
done
trap - INT

echo "run.sh: $id succeeded in $(( $(date +%s) - start ))s."
# The result, downloaded; a problem JSON is shown and never kept as .h5.
if ! curl --fail-with-body -sS -o "$result.part" "$base/v1/jobs/$id/result"; then
  echo "run.sh: the result could not be downloaded:" >&2
  cat "$result.part" >&2; echo >&2
  rm -f "$result.part"
  exit 1
fi
mv "$result.part" "$result"
summary=$(curl --fail-with-body -sS "$base/v1/jobs/$id/summary")

echo
echo "Per cycle:"
nw=$(jq '.warnings | length' <<<"$summary")
if "$bin" summary --help 2>&1 | grep -q -- '--table'; then
  # The table, then the run's validity and warnings.
  "$bin" summary --table "$result"
  if [[ "$nw" == 0 ]]; then echo "warnings: none"; fi
else
  jq -r '
    def f(n): if . == null then "-" else (. * 1000 | round / 1000 | tostring) end
              | (" " * (n - length)) + .;
    "cycle   peak kN  settlement mm  resilient mm  K kN/mm  max contact N  through pad",
    (.cycles[] | "\(.cycle | tostring | (" " * (5 - length)) + .)\(.peak_force_kN | f(10))\(.permanent_settlement_mm | f(15))\(.resilient_displacement_mm | f(14))\(.stiffness_kN_per_mm | f(9))\(.max_contact_force_N | f(15))\(.sleeper_ballast_load_fraction | f(13))"),
    "",
    (if .valid == false then "valid: no (docs/results.md, A valid run)", ((.invalid_reasons // [])[] | "  - " + .)
     else "valid: yes" end),
    "",
    (if (.warnings | length) == 0 then "warnings: none" else "warnings:", (.warnings[] | "  - " + .) end)' <<<"$summary"
fi
cat <<MSG

Result:   $result   (boxdem summary $result)
Web page: $base/
Stop the service: $stop_cmd
MSG
