#!/usr/bin/env bash
# bench/ab.sh without oha, for a host where `cargo install oha` fails (oha 1.17 with `--locked`
# wants a yanked actix-web 4.19.0, without it a dependency needs rustc 1.96): interleaved A/B of
# release server builds with curl, every round starting each build in turn.
#
#   bench/ab_curl.sh [--rounds 5] [--small 150] [--large 21] [--port 18093] BIN_A BIN_B [BIN_C …]
#
# Per build and round: req/s of 4 curl clients each posting the 384×512 JPEG `--small` times on its
# own connection (so curl's start-up is included: compare builds, not with oha's figures), the p50
# of `--large` sequential posts of the 4000×3000 JPEG on one connection (both `default`, overlay
# inline), and the server's VmHWM. Needs the bodies `bench/load.sh` writes to target/load (or
# `bench_stages fixture`, as there).
set -euo pipefail
# The URLs below are passed unquoted (one word each): no glob may expand the `?` in them.
set -f
cd "$(dirname "$0")/.."
ROUNDS=5
SMALL_N=150
LARGE_N=21
PORT=18093
BINS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) ROUNDS="$2"; shift 2 ;;
    --small) SMALL_N="$2"; shift 2 ;;
    --large) LARGE_N="$2"; shift 2 ;;
    --port) PORT="$2"; shift 2 ;;
    *) BINS+=("$1"); shift ;;
  esac
done
[[ ${#BINS[@]} -gt 0 ]] || { echo "usage: bench/ab_curl.sh [--rounds N] [--small N] [--large N] [--port P] BIN_A [BIN_B …]" >&2; exit 2; }
SMALL=target/load/photo_384x512.jpg
LARGE=target/load/photo_4000x3000.jpg
for f in "$SMALL" "$LARGE"; do
  [[ -e "$f" ]] || { echo "missing $f: run bench/load.sh once first" >&2; exit 2; }
done
URL="http://127.0.0.1:$PORT/v1/analyze?preset=default"
# `n` copies of the URL, each with its own output (curl applies -o to one URL).
urls() { for _ in $(seq "$1"); do printf -- '-o /dev/null %s ' "$URL"; done; }
echo "load: $(uptime)"
echo "| round | server | 384×512 c=4 req/s | 12 MP c=1 p50 ms | VmHWM MB |"
echo "|---:|---|---:|---:|---:|"
for round in $(seq "$ROUNDS"); do
  for bin in "${BINS[@]}"; do
    "$bin" serve --addr "127.0.0.1:$PORT" > /dev/null 2>&1 &
    pid=$!
    trap 'kill "$pid" 2> /dev/null || true' EXIT
    up=
    for _ in $(seq 100); do curl -fsS "http://127.0.0.1:$PORT/healthz" > /dev/null 2>&1 && { up=1; break; }; sleep 0.1; done
    [[ -n "$up" ]] || { echo "$bin did not answer /healthz on port $PORT" >&2; exit 1; }
    t0=$(date +%s.%N)
    clients=()
    for _ in 1 2 3 4; do
      # shellcheck disable=SC2046
      # --fail: a refused request (413, 503) is an error, not a fast success.
      curl -sf -H 'Content-Type: image/jpeg' --data-binary "@$SMALL" $(urls "$SMALL_N") > /dev/null &
      clients+=($!)
    done
    for c in "${clients[@]}"; do
      wait "$c" || { echo "$bin: a 384×512 request failed (curl exit $?)" >&2; exit 1; }
    done
    t1=$(date +%s.%N)
    rps=$(python3 -c "print('%.1f' % (4 * $SMALL_N / ($t1 - $t0)))")
    # shellcheck disable=SC2046
    p50=$(curl -sf -w '%{time_total}\n' -H 'Content-Type: image/jpeg' --data-binary "@$LARGE" $(urls "$LARGE_N") \
      | sort -n | awk '{a[NR] = $1} END {printf "%.1f", 1000 * (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2)}')
    hwm=$(awk '/VmHWM/ {printf "%.0f", $2 / 1024}' "/proc/$pid/status")
    kill "$pid"; wait "$pid" 2> /dev/null || true
    echo "| $round | $bin | $rps | $p50 | $hwm |"
  done
done
echo "load: $(uptime)"
