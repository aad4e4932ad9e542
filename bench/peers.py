#!/usr/bin/env python3
"""Times the peer implementations of plantbranch's stages, one JSON object a line (bench/compare_peers.sh).

Usage: peers.py --mask-dir DIR [--runs N] IMAGE...

For each image and preset, mirroring ours as shipped (src/pipeline/mod.rs `Options::paper` and
`Options::default_preset`): paper: sigmas [0.55], gamma 7, full size; default: one sigma 2, gamma
auto (half the largest Hessian norm, as our c = auto), the photo first area-downscaled
(cv2.INTER_AREA) to a longest side of 512 px when larger (`ANALYSIS_SIDE_PX`):
  scikit-image  frangi(black_ridges=True) -> threshold_otsu -> remove_small_objects(50, 8-connected)
                -> hough_line (1 degree, 1 px) -> hough_line_peaks(num_peaks=20)
  OpenCV        cv2.HoughLines(rho=1, theta=1 degree) on the same mask as ours (mask_{preset}_{W}x{H}.png
                written by `bench_stages stages --mask-dir DIR`); skimage's Hough also runs on that mask.
'pipeline' is the whole skimage chain from the JPEG bytes (cv2.imdecode) to the Hough peaks, without an
overlay or JSON, so the comparison is in the peers' favour.
"""

import argparse
import json
import os
import statistics
import sys
import time

import cv2
import numpy as np
import skimage
from skimage.color import rgb2gray
from skimage.filters import frangi, threshold_otsu
from skimage.morphology import remove_small_objects
from skimage.transform import hough_line, hough_line_peaks

PRESETS = {
    "paper": {"sigmas": [0.55], "gamma": 7.0, "peak_ratio": 0.5, "max_side_px": 0},
    "default": {"sigmas": [2.0], "gamma": None, "peak_ratio": 0.3, "max_side_px": 512},
}
THETAS = np.deg2rad(np.arange(-90.0, 90.0, 1.0))


def median_ms(runs, f):
    f()  # warm-up
    times = []
    for _ in range(max(runs, 1)):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def emit(image, preset, stage, ms, runs, **extra):
    line = {"side": "python", "image": image, "preset": preset, "stage": stage, "ms": round(ms, 4), "runs": runs}
    line.update(extra)
    print(json.dumps(line), flush=True)


def decode(data):
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def gray255(rgb):
    return rgb2gray(rgb) * 255.0  # the same 0-255 scale as ours (the gamma=7 of `paper` is on it)


def vessel(gray, p):
    return frangi(gray, sigmas=p["sigmas"], black_ridges=True, alpha=0.5, beta=0.5, gamma=p["gamma"])


def size_filter(mask):
    try:
        return remove_small_objects(mask, max_size=49, connectivity=2)  # skimage >= 0.26 spelling
    except TypeError:
        return remove_small_objects(mask, min_size=50, connectivity=2)


def sk_hough(mask, ratio):
    h, theta, d = hough_line(mask, theta=THETAS)
    return hough_line_peaks(h, theta, d, num_peaks=20, threshold=ratio * h.max())


def fit_within(rgb, max_side_px):
    """The photo area-downscaled so that its longest side is max_side_px (0: never), as ours."""
    h, w = rgb.shape[:2]
    if max_side_px == 0 or max(w, h) <= max_side_px:
        return rgb
    scale = max_side_px / max(w, h)
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)


def pipeline(data, p):
    v = vessel(gray255(fit_within(decode(data), p["max_side_px"])), p)
    mask = size_filter(v > threshold_otsu(v))
    return sk_hough(mask, p["peak_ratio"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("images", nargs="+")
    ap.add_argument("--mask-dir", required=True)
    ap.add_argument("--runs", type=int, default=0, help="0: 7 below 1 MP, 3 above")
    args = ap.parse_args()
    versions = {"skimage": skimage.__version__, "numpy": np.__version__, "opencv": cv2.__version__}
    print(json.dumps({"side": "python", "versions": versions, "cv2_threads": cv2.getNumThreads()}), flush=True)
    for path in args.images:
        data = open(path, "rb").read()
        rgb = decode(data)
        h, w = rgb.shape[:2]
        name = f"{w}x{h}"
        runs = args.runs or (7 if w * h < 1_000_000 else 3)
        emit(name, "-", "decode", median_ms(runs, lambda: decode(data)), runs)
        g = gray255(rgb)
        emit(name, "-", "gray", median_ms(runs, lambda: gray255(rgb)), runs)
        for preset, p in PRESETS.items():
            emit(name, preset, "vesselness", median_ms(runs, lambda: vessel(g, p)), runs)
            v = vessel(g, p)
            emit(name, preset, "threshold", median_ms(runs, lambda: v > threshold_otsu(v)), runs)
            mask = v > threshold_otsu(v)
            emit(name, preset, "size_filter", median_ms(runs, lambda: size_filter(mask)), runs)
            ours = cv2.imread(os.path.join(args.mask_dir, f"mask_{preset}_{name}.png"), cv2.IMREAD_GRAYSCALE)
            if ours is None:
                sys.exit(f"missing mask_{preset}_{name}.png in {args.mask_dir}: run bench_stages first")
            ours_bool = ours > 0
            fg = int(ours_bool.sum())
            t = median_ms(runs, lambda: sk_hough(ours_bool, p["peak_ratio"]))
            emit(name, preset, "hough_transform_peaks", t, runs, foreground_px=fg, impl="skimage")
            acc, _, _ = hough_line(ours_bool, theta=THETAS)
            threshold = max(1, int(np.ceil(p["peak_ratio"] * acc.max())))
            t = median_ms(runs, lambda: cv2.HoughLines(ours, 1, np.pi / 180, threshold))
            lines = cv2.HoughLines(ours, 1, np.pi / 180, threshold)
            emit(name, preset, "cv2_houghlines", t, runs, foreground_px=fg, impl="opencv",
                 threshold=threshold, lines=0 if lines is None else len(lines))
            t = median_ms(runs, lambda: pipeline(data, p))
            emit(name, preset, "pipeline", t, runs, peaks=len(pipeline(data, p)[0]))


if __name__ == "__main__":
    main()
