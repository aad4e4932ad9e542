#!/usr/bin/env bash
# Fuzzing (README, "Fuzzing"): builds the cargo-fuzz targets in fuzz/ and runs each for a bounded time.
#
#   scripts/fuzz.sh                         # every target, FUZZ_SECONDS (default 60) each
#   FUZZ_SECONDS=600 scripts/fuzz.sh parse_params
#
# cargo-fuzz needs a nightly toolchain (-Z sanitizer flags). Without one this script prints
# "fuzz: skipped" and exits 0, so that a stable-only machine or CI is not broken by it.
# It installs cargo-fuzz only if missing. Exits 1 when a target crashed, panicked, ran out of
# memory or timed out, after printing each artifact and the commands to reproduce and minimise it.
#
# Environment: FUZZ_SECONDS (per target), FUZZ_SANITIZER (address, the default, or none: faster,
# without memory-error checks; our code is safe Rust, the decoders' dependencies are not all).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

seconds=${FUZZ_SECONDS:-60}
sanitizer=${FUZZ_SANITIZER:-address}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(decode_analyze parse_params)

if ! command -v rustup >/dev/null || ! rustup run nightly rustc --version >/dev/null 2>&1; then
    echo "fuzz: skipped: no nightly toolchain (cargo-fuzz needs one; rustup toolchain install nightly)"
    exit 0
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked --version 0.13.2
fi

# -a: debug assertions and overflow checks on, so a wrapped integer is a crash too.
flags=(--sanitizer "$sanitizer" --debug-assertions)
# One core per run: the analyses use rayon, and the machine is shared.
export RAYON_NUM_THREADS=1

start=$(date +%s)
cargo +nightly fuzz build "${flags[@]}"
echo "fuzz: built in $(($(date +%s) - start)) s"

# Per target: the largest input (bytes), the dictionary, and the allocation limit (MB): with
# DecodeLimits of 256×256 pixels, or a 96×48 photo, no legitimate run allocates more than a few MB
# at once, so a single malloc above it is a finding. -timeout turns a slow input into a finding too.
declare -A max_len=([decode_analyze]=8192 [parse_params]=2048)
declare -A malloc_mb=([decode_analyze]=256 [parse_params]=256)
declare -A dict=([decode_analyze]=image.dict [parse_params]=params.dict)
failed=()
for target in "${targets[@]}"; do
    corpus=$root/fuzz/corpus/$target
    artifacts=$root/fuzz/artifacts/$target
    mkdir -p "$corpus" "$artifacts"
    before=$(ls "$artifacts")
    echo "fuzz: $target for $seconds s"
    status=0
    # New inputs go to fuzz/corpus/ (ignored by git); fuzz/seeds/ is the committed seed corpus.
    cargo +nightly fuzz run "${flags[@]}" "$target" "$corpus" "$root/fuzz/seeds/$target" -- \
        -max_total_time="$seconds" -max_len="${max_len[$target]:-4096}" -timeout=10 \
        -rss_limit_mb=2048 -malloc_limit_mb="${malloc_mb[$target]:-256}" \
        -dict="$root/fuzz/dict/${dict[$target]}" -print_final_stats=1 || status=$?
    new=$(comm -13 <(echo "$before") <(ls "$artifacts") || true)
    if [ "$status" -ne 0 ] || [ -n "$new" ]; then
        failed+=("$target")
        echo "fuzz: $target FAILED (exit $status)"
        for a in $new; do
            echo "fuzz:   artifact fuzz/artifacts/$target/$a"
            echo "fuzz:   reproduce: cargo +nightly fuzz run ${flags[*]} $target fuzz/artifacts/$target/$a"
            echo "fuzz:   minimise:  cargo +nightly fuzz tmin ${flags[*]} $target fuzz/artifacts/$target/$a"
        done
    fi
done

if [ ${#failed[@]} -gt 0 ]; then
    echo "fuzz: crashes in: ${failed[*]}"
    exit 1
fi
echo "fuzz: ${#targets[@]} targets ran $seconds s each, no crash"
