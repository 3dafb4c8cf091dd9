#!/usr/bin/env bash
# The web page in a real headless browser (Debian's chromium): a `tiny` two-seed campaign runs
# on a real service; the jobs list, a job page and the campaign page are loaded, and the figures
# the browser drew are counted against the data behind them. Then the same page against a
# token-protected service: it loads, asks for the token, and the API refuses requests without it.
# Usage: page_test.sh BOXDEM_BINARY OUT_DIR   (screenshots are left in OUT_DIR)
set -euo pipefail
bin=$1
out=$2
mkdir -p "$out"
browser=$(command -v chromium || command -v chromium-browser || true)
if [[ -z "$browser" ]]; then
  echo "page_test: no chromium on PATH (deploy/install-deps.sh --with-browser installs it)" >&2
  exit 1
fi
work=$(mktemp -d /tmp/boxdem_page_XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "page_test: FAIL: $*" >&2
  exit 1
}

# A free port: bind 0 is not offered by the CLI, so try a few from a PID-derived start.
pick_port() {
  local p
  for p in $(seq $((20000 + $$ % 20000)) $((20100 + $$ % 20000))); do
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
      echo "$p"
      return
    fi
  done
  fail "no free port"
}

# chromium's headless mode waits for the page's requests within the virtual time budget.
dump() {  # URL FILE
  timeout 120 "$browser" --headless --no-sandbox --disable-gpu --no-first-run \
    --user-data-dir="$work/profile" --virtual-time-budget=20000 --dump-dom "$1" \
    >"$2" 2>"$work/chromium.log" || { tail -5 "$work/chromium.log" >&2; fail "chromium failed on $1"; }
}
shot() {  # URL FILE HEIGHT
  timeout 120 "$browser" --headless --no-sandbox --disable-gpu --no-first-run --hide-scrollbars \
    --user-data-dir="$work/profile" --virtual-time-budget=20000 --window-size="1500,$3" \
    --screenshot="$2" "$1" >/dev/null 2>>"$work/chromium.log" || fail "screenshot of $1"
}

port=$(pick_port)
base="http://127.0.0.1:$port"
"$bin" serve --port "$port" --data "$work/data" >"$work/server.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do curl -sf "$base/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done
curl -sf "$base/v1/health" >/dev/null || fail "server did not start: $(tail -3 "$work/server.log")"
"$bin" worker --data "$work/data" --threads 1 >"$work/worker.log" 2>&1 &
pids+=($!)

# The page's own headers: the policy allows only its own script, style and requests.
headers=$(curl -sfI "$base/")
grep -qi "^content-security-policy: default-src 'none'; script-src 'self'" <<<"$headers" ||
  fail "GET / has no Content-Security-Policy: $headers"
grep -qi '^content-type: text/html' <<<"$headers" || fail "GET / is not HTML"

# A name with markup and a quote: it must reach the page as text.
name='seeds <img src=x onerror=alert(1)> "q"'
campaign=$(curl -sf -X POST "$base/v1/campaigns" -H 'Content-Type: application/json' \
  -d "$(jq -n --arg n "$name" '{name: $n, base: {preset: "tiny", cycles: 2},
                                variants: {"v<i>1</i>": {}}, seeds: [1, 2]}')" | jq -r .id)
[[ "$campaign" == cmp_* ]] || fail "campaign not created"
for _ in $(seq 600); do
  state=$(curl -sf "$base/v1/campaigns/$campaign" | jq -r .state)
  [[ "$state" == queued || "$state" == running ]] || break
  sleep 0.5
done
[[ "$state" == succeeded ]] || fail "campaign ended $state: $(tail -5 "$work/worker.log")"
job=$(curl -sf "$base/v1/campaigns/$campaign" | jq -r '[.jobs[] | select(.kind == "box_test")][0].id')
cycles=$(curl -sf "$base/v1/jobs/$job/summary" | jq '.cycles | length')
[[ "$cycles" == 2 ]] || fail "the tiny job ran $cycles cycles, not 2"

# The job page: every listed figure drawn, each series with the points of its data.
expected=$(curl -sf "$base/v1/jobs/$job/figures" | jq '.figures | length')
((expected >= 10)) || fail "only $expected figures listed for $job"
dump "$base/#/jobs/$job" "$work/job.html"
drawn=$(grep -o 'data-figures="[0-9]*"' "$work/job.html" | grep -o '[0-9]*' || true)
[[ "$drawn" == "$expected" ]] || fail "job page drew ${drawn:-no} figures of $expected"
svgs=$(grep -o '<svg [^>]*data-figure="[a-z0-9_]*"' "$work/job.html" | wc -l)
[[ "$svgs" == "$expected" ]] || fail "job page has $svgs inline SVGs, not $expected"
series_points() {  # FILE FIGURE: the data-points of the figure's first series
  /usr/bin/python3 - "$1" "$2" <<'PY'
import re, sys
html = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'<svg [^>]*data-figure="%s".*?</svg>' % re.escape(sys.argv[2]), html, re.S)
s = re.search(r'class="series"[^>]*data-points="(\d+)"', m.group(0)) if m else None
print(s.group(1) if s else "none")
PY
}
[[ $(series_points "$work/job.html" fig10_settlement) == "$cycles" ]] ||
  fail "settlement figure does not show $cycles points"
curl -sf "$base/v1/jobs/$job/result" -o "$work/r.h5" || fail "result download"
read -r samples contacts < <(/usr/bin/python3 -c "
import h5py, sys
f = h5py.File(sys.argv[1], 'r')
print(len(f['observables/time']), len(f['connectivity/max_load/force_magnitude']))" "$work/r.h5")
disp=$(series_points "$work/job.html" fig09_displacement)
[[ "$disp" =~ ^[0-9]+$ ]] && ((disp > 100 && disp <= samples)) ||
  fail "displacement figure has $disp points for $samples samples"
[[ $(series_points "$work/job.html" fig13_network_max) != none ]] || fail "no force network"
/usr/bin/python3 - "$work/job.html" "$contacts" <<'PY' || fail "force network does not draw every contact"
import re, sys
html = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'<svg [^>]*data-figure="fig13_network_max".*?</svg>', html, re.S)
n = re.search(r'data-label="contacts" data-points="(\d+)"', m.group(0))
sys.exit(0 if n and int(n.group(1)) == int(sys.argv[2]) else 1)
PY
grep -q '<img src=x' "$work/job.html" && fail "a job name reached the page as markup"
shot "$base/#/jobs/$job" "$out/job_page.png" 2600

# The jobs list shows the jobs with their state.
dump "$base/" "$work/list.html"
grep -q "data-job=\"$job\"" "$work/list.html" || fail "jobs list lacks $job"
shot "$base/" "$out/jobs_list.png" 600

# The campaigns list links the campaign.
dump "$base/#/campaigns" "$work/campaigns.html"
grep -q "href=\"#/campaigns/$campaign\"" "$work/campaigns.html" || fail "campaigns list lacks $campaign"

# The campaign page: mean +- sd per variant with each seed's line.
expected=$(curl -sf "$base/v1/campaigns/$campaign/figures" | jq '.figures | length')
dump "$base/#/campaigns/$campaign" "$work/campaign.html"
drawn=$(grep -o 'data-figures="[0-9]*"' "$work/campaign.html" | grep -o '[0-9]*' || true)
[[ "$drawn" == "$expected" && "$expected" -ge 5 ]] || fail "campaign page drew ${drawn:-no} of $expected"
/usr/bin/python3 - "$work/campaign.html" <<'PY' || fail "campaign settlement figure lacks its mean or seed lines"
import re, sys
html = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'<svg [^>]*data-figure="fig10_settlement".*?</svg>', html, re.S)
labels = re.findall(r'class="series" data-label="([^"]*)" data-points="(\d+)"', m.group(0))
means = [n for l, n in labels if l.endswith(" mean")]
seeds = [n for l, n in labels if " seed " in l]
sys.exit(0 if means == ["2"] and seeds == ["2", "2"] else 1)
PY
grep -q '<img src=x' "$work/campaign.html" && fail "a campaign name reached the page as markup"
grep -q '<i>1</i>' "$work/campaign.html" && fail "a variant name reached the page as markup"
shot "$base/#/campaigns/$campaign" "$out/campaign_page.png" 2000

# With a token: the page loads without it and asks for it; the API refuses without it.
echo "s3cret-token-for-the-page-test" >"$work/token"
chmod 600 "$work/token"
tport=$(pick_port)
tbase="http://127.0.0.1:$tport"
"$bin" serve --port "$tport" --data "$work/data2" --token-file "$work/token" >"$work/server2.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do curl -sf "$tbase/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done
[[ $(curl -s -o /dev/null -w '%{http_code}' "$tbase/") == 200 ]] || fail "token service: / not 200"
[[ $(curl -s -o /dev/null -w '%{http_code}' "$tbase/v1/jobs") == 401 ]] || fail "/v1/jobs without token"
[[ $(curl -s -o /dev/null -w '%{http_code}' -H "Authorization: Bearer $(cat "$work/token")" \
  "$tbase/v1/jobs") == 200 ]] || fail "/v1/jobs with the token"
dump "$tbase/" "$work/token.html"
grep -q '<form id="token-form" class="token">' "$work/token.html" ||
  fail "the page does not ask for the token"
grep -q 'data-error="401"' "$work/token.html" || fail "the page does not report the 401"
shot "$tbase/" "$out/token_prompt.png" 500

echo "page_test: ok (job $job, campaign $campaign; screenshots in $out)"
