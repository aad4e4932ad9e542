#!/usr/bin/env bash
# Peer comparison: our stages (examples/bench_stages.rs) against scikit-image and OpenCV
# (bench/peers.py) on the same images and the same masks, both timed in this one run.
#
#   bench/compare_peers.sh [--runs N] [--rounds R]
#
# N: Rust runs per stage (default 51). R (default 3): the three sides (ours, ours on one thread,
# the peers) run R times in turn, and each figure is the fastest of its R medians, so that a host
# whose speed drifts over the minutes (docs/performance.md) slows every side alike.
#
# Creates a throw-away venv in target/peers-venv (pip: scikit-image, numpy, opencv-python-headless),
# builds the example in release mode, writes the images and masks to target/peers/, prints a
# Markdown table of medians and ratios, and keeps the raw JSON lines in target/peers/results.jsonl.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=51
ROUNDS=3
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) RUNS="$2"; shift 2 ;;
    --rounds) ROUNDS="$2"; shift 2 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
done
OUT=target/peers
VENV=target/peers-venv
mkdir -p "$OUT"

if [[ ! -x "$VENV/bin/python" ]]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --upgrade pip
fi
"$VENV/bin/pip" install --quiet scikit-image numpy opencv-python-headless

cargo build --release --quiet --example bench_stages
BIN="${CARGO_TARGET_DIR:-target}/release/examples/bench_stages"

# The same photo at the sizes of benches/pipeline.rs (Triangle resize, JPEG quality 75).
"$BIN" fixture tests/fixtures/original_image.jpg "$OUT/photo_384x512.jpg" 384 512
"$BIN" fixture tests/fixtures/original_image.jpg "$OUT/photo_1024x768.jpg" 1024 768
IMAGES=("$OUT/photo_384x512.jpg" "$OUT/photo_1024x768.jpg")

echo "load before: $(uptime)" >&2
for _ in $(seq "$ROUNDS"); do
  "$BIN" stages "${IMAGES[@]}" --runs "$RUNS" --mask-dir "$OUT"
  RAYON_NUM_THREADS=1 "$BIN" stages "${IMAGES[@]}" --runs "$RUNS" --mask-dir "$OUT" \
    | sed 's/"side":"rust"/"side":"rust1"/'
  "$VENV/bin/python" bench/peers.py --mask-dir "$OUT" "${IMAGES[@]}"
done > "$OUT/results.jsonl"
echo "load after:  $(uptime)" >&2

"$VENV/bin/python" - "$OUT/results.jsonl" "$ROUNDS" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
meta = [r for r in rows if "versions" in r]
t = {}  # the fastest median of the rounds
for r in rows:
    if "stage" in r:
        key = (r["side"], r["image"], r["preset"], r["stage"])
        t[key] = min(t.get(key, r["ms"]), r["ms"])
rounds = sys.argv[2]
threads = next(r["threads"] for r in rows if r.get("side") == "rust")
print(f"peers: {meta[0]['versions'] if meta else '?'}; OpenCV threads {meta[0]['cv2_threads'] if meta else '?'}; "
      f"ours: rayon {threads} threads ('ours 1T': RAYON_NUM_THREADS=1); fastest median of {rounds} rounds\n")
pairs = [  # (label, our stage, peer stage, peer name)
    ("decode (JPEG → RGB)", "decode", "decode", "cv2.imdecode"),
    ("grey", "gray", "gray", "skimage rgb2gray"),
    ("vesselness", "vesselness", "vesselness", "skimage frangi"),
    ("Otsu + binarise", "threshold", "threshold", "skimage threshold_otsu"),
    ("size filter", "size_filter", "size_filter", "skimage remove_small_objects"),
    ("Hough transform + peaks", "hough_transform_peaks", "hough_transform_peaks", "skimage hough_line + peaks"),
    ("Hough transform + peaks", "hough_transform_peaks", "cv2_houghlines", "cv2.HoughLines"),
    ("whole analysis¹", "whole", "pipeline", "skimage chain²"),
]
print("| image | preset | stage | peer | ours ms | ours 1T ms | peer ms | peer / ours | peer / ours 1T |")
print("|---|---|---|---|---:|---:|---:|---:|---:|")
for image in sorted({k[1] for k in t}, key=lambda s: int(s.split("x")[0]) * int(s.split("x")[1])):
    for preset in ["paper", "default"]:
        for label, ours, peer, peer_name in pairs:
            p = "-" if ours in ("decode", "gray") else preset
            if ours in ("decode", "gray") and preset == "default":
                continue
            a, a1 = t.get(("rust", image, p, ours)), t.get(("rust1", image, p, ours))
            b = t.get(("python", image, p, peer))
            if a is None or b is None:
                continue
            r1 = f"{b / a1:.1f}×" if a1 else "–"
            print(f"| {image} | {p} | {label} | {peer_name} | {a:.3f} | {a1:.3f} | {b:.3f} | {b / a:.1f}× | {r1} |")
print("\n¹ ours: decode → analysis → JSON with the overlay PNG inline (the shipped preset).")
print("² peers: cv2.imdecode → (default: cv2.resize INTER_AREA to 512 px) → rgb2gray → frangi (default: σ 2) → "
      "threshold_otsu → remove_small_objects → hough_line → hough_line_peaks; no overlay, no JSON.")
EOF
