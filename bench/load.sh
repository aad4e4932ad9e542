#!/usr/bin/env bash
# Load benchmark of the release server with oha (https://github.com/hatoo/oha).
#
#   bench/load.sh [--duration 10s] [--port 18080] [--server BIN] [--workers N]
#
# BIN defaults to the release build in $CARGO_TARGET_DIR (or target/); --server runs another
# binary (e.g. a baseline build) under the same load without building, --workers passes
# `serve --workers N`.
#
# Installs oha into target/tools if missing, builds target/release/plantbranch, starts
# `plantbranch serve` on 127.0.0.1:PORT, and POSTs raw JPEG bodies (Content-Type: image/jpeg,
# default preset, overlay inline in the JSON):
#   384×512   at concurrency 1, 4 and 32
#   4000×3000 at concurrency 1, 4 and 32
# Prints requests/s, p50/p99 latency, status counts, and the server's peak RSS (VmHWM) after each phase.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=10s
PORT=18080
SERVER_BIN=
WORKERS=()
TARGET="${CARGO_TARGET_DIR:-target}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --duration) DURATION="$2"; shift 2 ;;
    --port) PORT="$2"; shift 2 ;;
    --server) SERVER_BIN="$2"; shift 2 ;;
    --workers) WORKERS=(--workers "$2"); shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
OUT=target/load
mkdir -p "$OUT"

OHA=target/tools/bin/oha
if [[ ! -x "$OHA" ]]; then
  cargo install oha --locked --root target/tools
fi
[[ -n "$SERVER_BIN" ]] || cargo build --release --quiet --bin plantbranch --example bench_stages
BIN="${SERVER_BIN:-$TARGET/release/plantbranch}"

# The 384×512 photo as in benches/pipeline.rs; a 12 MP photo from the shared VIS fixture.
"$TARGET/release/examples/bench_stages" fixture tests/fixtures/original_image.jpg "$OUT/photo_384x512.jpg" 384 512
BIG_SRC=/work/shared/fixtures/VIS_SV_0_z1_h1_g0_e82_117770.jpg
[[ -f "$BIG_SRC" ]] || BIG_SRC=tests/fixtures/original_image.jpg
"$TARGET/release/examples/bench_stages" fixture "$BIG_SRC" "$OUT/photo_4000x3000.jpg" 4000 3000

LOG="$OUT/server.log"
"$BIN" serve --addr "127.0.0.1:$PORT" "${WORKERS[@]}" > "$LOG" 2>&1 &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  curl -fsS "http://127.0.0.1:$PORT/healthz" > /dev/null 2>&1 && break
  sleep 0.1
done
URL="http://127.0.0.1:$PORT/v1/analyze?preset=default"

# Sanity: one request of each size answers 200 with a count.
for f in "$OUT/photo_384x512.jpg" "$OUT/photo_4000x3000.jpg"; do
  curl -fsS -H 'Content-Type: image/jpeg' --data-binary "@$f" "$URL" \
    | python3 -c "import json,sys; r=json.load(sys.stdin); print('sanity', sys.argv[1], 'count', r['count'], 'timings_ms', r['timings_ms'], 'overlay_png chars', len(r.get('overlay_png', '')))" "$f"
done

peak_rss() { awk '/VmHWM/ {printf "%.0f MB", $2 / 1024}' "/proc/$SERVER/status"; }

echo "server: $BIN ${WORKERS[*]}; load: $(uptime)"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "| body | concurrency | duration | req/s | p50 ms | p99 ms | max ms | statuses | server VmHWM after | load (1-min) |"
echo "|---|---:|---|---:|---:|---:|---:|---|---:|---:|"
run() {
  local file="$1" conc="$2" label="$3"
  local json="$OUT/oha_${label}_c${conc}.json"
  "$OHA" -z "$DURATION" -c "$conc" -m POST -T image/jpeg -D "$file" --no-tui --output-format json "$URL" > "$json"
  python3 - "$json" "$label" "$conc" "$DURATION" "$(peak_rss)" "$(cut -d' ' -f1 /proc/loadavg)" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
label, conc, duration, rss, load = sys.argv[2:7]
s = r["summary"]
p = r["latencyPercentiles"]
ms = lambda v: f"{v * 1e3:.1f}" if v is not None else "–"
statuses = ", ".join(f"{k}: {v}" for k, v in sorted(r.get("statusCodeDistribution", {}).items()))
errors = r.get("errorDistribution", {})
if errors:
    statuses += "; errors: " + ", ".join(f"{k}: {v}" for k, v in errors.items())
print(f"| {label} | {conc} | {duration} | {s['requestsPerSec']:.1f} | {ms(p.get('p50'))} | {ms(p.get('p99'))} "
      f"| {ms(s.get('slowest'))} | {statuses} | {rss} | {load} |")
EOF
}
run "$OUT/photo_384x512.jpg" 1 384x512
run "$OUT/photo_384x512.jpg" 4 384x512
run "$OUT/photo_384x512.jpg" 32 384x512
run "$OUT/photo_4000x3000.jpg" 1 4000x3000
run "$OUT/photo_4000x3000.jpg" 4 4000x3000
run "$OUT/photo_4000x3000.jpg" 32 4000x3000
echo
echo "server peak RSS (VmHWM) at the end: $(peak_rss); $(uptime)"
