#!/usr/bin/env bash
# Time and memory versus pixel count at the three sizes of benches/pipeline.rs.
#
#   bench/scaling.sh
#
# 1. `bench_stages stages` at 384×512, 1024×768 and 4000×3000 (the analysis at the size given,
#    max_side_px = 0, plus the whole request with the shipped preset), then a least-squares fit of
#    log(time) against log(pixels) per preset: time ∝ pixels^exponent.
# 2. Peak RSS of `plantbranch analyze IMAGE --preset P --overlay OUT.png` at each size (/usr/bin/time -v),
#    with the shipped presets (default analyses a copy of at most max_side_px; paper the full size).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=target/scaling
mkdir -p "$OUT"
cargo build --release --quiet --bin plantbranch --example bench_stages
EX="${CARGO_TARGET_DIR:-target}/release/examples/bench_stages"
for size in "384 512" "1024 768" "4000 3000"; do
  set -- $size
  "$EX" fixture tests/fixtures/original_image.jpg "$OUT/photo_$1x$2.jpg" "$1" "$2"
done
echo "load before: $(uptime)"
{
  "$EX" stages "$OUT/photo_384x512.jpg" --runs 21
  "$EX" stages "$OUT/photo_1024x768.jpg" --runs 11
  "$EX" stages "$OUT/photo_4000x3000.jpg" --runs 3
} > "$OUT/stages.jsonl"
echo "load after:  $(uptime)"
python3 - "$OUT/stages.jsonl" <<'EOF'
import json, math, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
px = lambda s: int(s.split("x")[0]) * int(s.split("x")[1])
t = {(r["image"], r["preset"], r["stage"]): r["ms"] for r in rows}
images = sorted({r["image"] for r in rows}, key=px)
def fit(points):
    xs = [math.log(p) for p, _ in points]; ys = [math.log(m) for _, m in points]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
print("| preset | stage | " + " | ".join(f"{i} ms" for i in images) + " | exponent |")
print("|---|---|" + "---:|" * (len(images) + 1))
for preset in ["paper", "default"]:
    for stage in ["vesselness", "threshold", "size_filter", "hough_transform", "hough_peaks", "hough_segments",
                  "branches", "overlay_draw", "png_encode", "analyze", "whole", "whole_scaled"]:
        pts = [(px(i), t[(i, preset, stage)]) for i in images if (i, preset, stage) in t]
        if len(pts) < 2:
            continue
        cells = " | ".join(f"{m:.2f}" for _, m in pts)
        print(f"| {preset} | {stage} | {cells} | {fit(pts):.2f} |")
for stage in ["decode", "gray"]:
    pts = [(px(i), t[(i, "-", stage)]) for i in images]
    print(f"| – | {stage} | " + " | ".join(f"{m:.2f}" for _, m in pts) + f" | {fit(pts):.2f} |")
print("\n(`analyze` and the stages: at the size given; `whole`: decode → JSON + overlay PNG with the shipped preset; `whole_scaled`: the same with the DCT-scaled JPEG decode.)")
EOF
echo
echo "| image | preset | wall s | peak RSS (MB) |"
echo "|---|---|---:|---:|"
for img in "$OUT"/photo_384x512.jpg "$OUT"/photo_1024x768.jpg "$OUT"/photo_4000x3000.jpg; do
  for preset in paper default; do
    /usr/bin/time -v "${CARGO_TARGET_DIR:-target}/release/plantbranch" analyze "$img" --preset "$preset" --overlay "$OUT/overlay.png" \
      > /dev/null 2> "$OUT/time.txt"
    rss=$(awk -F: '/Maximum resident set size/ {printf "%.0f", $2 / 1024}' "$OUT/time.txt")
    wall=$(awk '/Elapsed \(wall clock\)/ {print $NF}' "$OUT/time.txt")
    echo "| $(basename "$img" .jpg | sed 's/photo_//') | $preset | $wall | $rss |"
  done
done
echo "load: $(uptime)"
