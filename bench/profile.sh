#!/usr/bin/env bash
# Where the time goes: profiles the whole request path (decode → analysis → JSON + overlay PNG) of
# `bench_stages loop` and prints the top functions by self time.
#
#   bench/profile.sh [IMAGE] [--preset default|paper] [--model lines|skeleton] [--runs N] [--callgrind] [--pool]
#
# --pool runs the requests as the service does (one job on a rayon pool, stages serial).
# Default: `perf record -e cpu-clock` (a software event: works in containers without PMU access) on
# the release example (symbols are kept in release builds). With --callgrind: valgrind's callgrind
# on a release build with debug info in target/profiling (a separate target dir, so the normal
# release artefacts are not rebuilt; under $CARGO_TARGET_DIR when set) — instruction counts,
# insensitive to the machine's load.
set -euo pipefail
cd "$(dirname "$0")/.."
IMAGE=target/peers/photo_384x512.jpg
PRESET=default
RUNS=
TOOL=perf
POOL=
MODEL=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --preset) PRESET="$2"; shift 2 ;;
    --model) MODEL=(--model "$2"); shift 2 ;;
    --runs) RUNS="$2"; shift 2 ;;
    --callgrind) TOOL=callgrind; shift ;;
    --pool) POOL=--pool; shift ;;
    *) IMAGE="$1"; shift ;;
  esac
done
TARGET="${CARGO_TARGET_DIR:-target}"
OUT="$TARGET/profile"
mkdir -p "$OUT"
if [[ ! -f "$IMAGE" ]]; then
  cargo build --release --quiet --example bench_stages
  "$TARGET/release/examples/bench_stages" fixture tests/fixtures/original_image.jpg "$IMAGE" 384 512
fi
echo "load: $(uptime)"
if [[ "$TOOL" == perf ]]; then
  cargo build --release --quiet --example bench_stages
  perf record -e cpu-clock -F 2000 -o "$OUT/perf.data" -- \
    "$TARGET/release/examples/bench_stages" loop "$IMAGE" --preset "$PRESET" ${MODEL[@]+"${MODEL[@]}"} --runs "${RUNS:-300}" $POOL 2>&1 | grep -v '^\[' || true
  perf report -i "$OUT/perf.data" --no-children --sort symbol --stdio 2>/dev/null \
    | grep -v '^#' | grep -v '^$' | head -30
else
  CARGO_PROFILE_RELEASE_DEBUG=true CARGO_TARGET_DIR="$TARGET/profiling" \
    cargo build --release --quiet --example bench_stages
  valgrind --tool=callgrind --callgrind-out-file="$OUT/callgrind.out" \
    "$TARGET/profiling/release/examples/bench_stages" loop "$IMAGE" --preset "$PRESET" ${MODEL[@]+"${MODEL[@]}"} --runs "${RUNS:-5}" $POOL 2>&1 | tail -3
  callgrind_annotate "$OUT/callgrind.out" 2>/dev/null | head -45
fi
