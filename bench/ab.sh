#!/usr/bin/env bash
# Interleaved A/B of release server builds, for a host whose speed drifts from minute to minute:
# every round starts each build in turn on 127.0.0.1:PORT, measures it, and stops it, so the
# builds share the same minutes.
#
#   bench/ab.sh [--rounds 4] [--duration 3s] [--port 18090] BIN_A BIN_B [BIN_C …]
#
# Per build and round: req/s at c = 4 posting the 384×512 JPEG, p50 ms at c = 1 posting the
# 4000×3000 JPEG (both `default`, overlay inline), and the server's VmHWM. Needs the bodies and
# oha that `bench/load.sh` writes to target/load and target/tools (run it once first).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=4
DURATION=3s
PORT=18090
BINS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) ROUNDS="$2"; shift 2 ;;
    --duration) DURATION="$2"; shift 2 ;;
    --port) PORT="$2"; shift 2 ;;
    *) BINS+=("$1"); shift ;;
  esac
done
OHA=target/tools/bin/oha
SMALL=target/load/photo_384x512.jpg
LARGE=target/load/photo_4000x3000.jpg
for f in "$OHA" "$SMALL" "$LARGE"; do
  [[ -e "$f" ]] || { echo "missing $f: run bench/load.sh once first" >&2; exit 2; }
done
URL="http://127.0.0.1:$PORT/v1/analyze?preset=default"
field() { python3 -c 'import json, sys
r = json.load(sys.stdin)
print("%.1f" % (r["summary"]["requestsPerSec"] if sys.argv[1] == "rps" else r["latencyPercentiles"]["p50"] * 1e3))' "$1"; }
echo "load: $(uptime)"
echo "| round | server | 384×512 c=4 req/s | 12 MP c=1 p50 ms | VmHWM MB |"
echo "|---:|---|---:|---:|---:|"
for round in $(seq "$ROUNDS"); do
  for bin in "${BINS[@]}"; do
    "$bin" serve --addr "127.0.0.1:$PORT" > /dev/null 2>&1 &
    pid=$!
    for _ in $(seq 100); do curl -fsS "http://127.0.0.1:$PORT/healthz" > /dev/null 2>&1 && break; sleep 0.1; done
    rps=$("$OHA" -z "$DURATION" -c 4 -m POST -T image/jpeg -D "$SMALL" --no-tui --output-format json "$URL" | field rps)
    p50=$("$OHA" -z "$DURATION" -c 1 -m POST -T image/jpeg -D "$LARGE" --no-tui --output-format json "$URL" | field p50)
    hwm=$(awk '/VmHWM/ {printf "%.0f", $2 / 1024}' "/proc/$pid/status")
    kill "$pid"; wait "$pid" 2> /dev/null || true
    echo "| $round | $bin | $rps | $p50 | $hwm |"
  done
done
echo "load: $(uptime)"
