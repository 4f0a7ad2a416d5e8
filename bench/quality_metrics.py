#!/usr/bin/python3
"""bench/quality_metrics.py: PSNR and SSIM between pairs of PNG images (test against reference).

usage:
  quality_metrics.py [--label L] [--quiet] [--json OUT.json] TEST_DIR REF_DIR
      compares every view_*.png of TEST_DIR with the file of the same name in REF_DIR
  quality_metrics.py [--label L] [--quiet] [--json OUT.json] --pairs TEST1 REF1 [TEST2 REF2 ...]

Prints one line per pair ("name psnr_db ssim"), then a summary line
  "<label> n=N psnr_mean=.. psnr_min=.. ssim_mean=.. ssim_min=.."
(--quiet prints only the summary). Exit 1 on unreadable or mismatched images.

Definitions (so numbers can be compared with other papers' tables):
- Images are composited over black first (an RGBA PNG is taken as straight alpha: rgb * a), then
  scaled to [0, 1]. 16-bit grey PNGs keep their precision; PIL reads 16-bit RGB(A) PNGs as 8 bits
  per channel, so compare 8-bit images (what ibvr-render and `truth --over` write).
- PSNR: 10 log10(1 / MSE) over the R, G, B channels of all pixels (peak 1). Identical images give
  inf; the mean over pairs then is inf as well, which is reported honestly rather than clamped.
- SSIM: Wang, Bovik, Sheikh, Simoncelli 2004, on luminance Y = 0.299 R + 0.587 G + 0.114 B (Rec. 601,
  as MATLAB's ssim on rgb2gray), 11x11 Gaussian window with sigma 1.5 (normalised, separable),
  K1 = 0.01, K2 = 0.03, L = 1, statistics over the 'valid' region only (no padding, as in the
  reference implementation), mean of the SSIM map. --ssim-channels rgb averages the per-channel SSIM
  instead.
"""
import argparse
import json
import math
import os
import sys

import numpy as np
from PIL import Image

kK1 = 0.01
kK2 = 0.03
kWindow = 11
kSigma = 1.5


def load_over_black(path):
    """Returns an H x W x 3 float64 array in [0, 1]: the PNG composited over black."""
    try:
        img = Image.open(path)
        img.load()
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: cannot read image: {err}") from err
    mode = img.mode
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        # 16-bit grey: PIL has no 16-bit RGB(A) mode, but 16-bit grey survives as I;16.
        arr = np.asarray(img, dtype=np.float64) / 65535.0
        return np.repeat(arr[:, :, None], 3, axis=2)
    if mode not in ("RGB", "RGBA"):
        img = img.convert("RGBA" if "A" in mode or mode == "P" else "RGB")
    arr = np.asarray(img, dtype=np.float64) / 255.0
    if arr.shape[2] == 4:
        return arr[:, :, :3] * arr[:, :, 3:4]
    return arr


def psnr(a, b):
    mse = float(np.mean((a - b) ** 2))
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(1.0 / mse)


def gaussian_kernel():
    x = np.arange(kWindow, dtype=np.float64) - (kWindow - 1) / 2.0
    g = np.exp(-(x * x) / (2.0 * kSigma * kSigma))
    return g / g.sum()


def filter_valid(img, g):
    """Separable 'valid' correlation of a 2-D image with the 1-D kernel g along both axes."""
    n = g.size
    h, w = img.shape
    # Rows: sum of shifted slices (exact, no FFT rounding; n = 11 keeps it cheap).
    tmp = np.zeros((h, w - n + 1), dtype=np.float64)
    for k in range(n):
        tmp += g[k] * img[:, k:k + w - n + 1]
    out = np.zeros((h - n + 1, w - n + 1), dtype=np.float64)
    for k in range(n):
        out += g[k] * tmp[k:k + h - n + 1, :]
    return out


def ssim_gray(x, y):
    if x.shape[0] < kWindow or x.shape[1] < kWindow:
        raise ValueError(f"image {x.shape[1]}x{x.shape[0]} is smaller than the {kWindow}x{kWindow} SSIM window")
    g = gaussian_kernel()
    c1 = (kK1 * 1.0) ** 2
    c2 = (kK2 * 1.0) ** 2
    mu_x = filter_valid(x, g)
    mu_y = filter_valid(y, g)
    sxx = filter_valid(x * x, g) - mu_x * mu_x
    syy = filter_valid(y * y, g) - mu_y * mu_y
    sxy = filter_valid(x * y, g) - mu_x * mu_y
    num = (2.0 * mu_x * mu_y + c1) * (2.0 * sxy + c2)
    den = (mu_x * mu_x + mu_y * mu_y + c1) * (sxx + syy + c2)
    return float(np.mean(num / den))


def ssim(a, b, channels):
    if channels == "rgb":
        return float(np.mean([ssim_gray(a[:, :, c], b[:, :, c]) for c in range(3)]))
    wts = np.array([0.299, 0.587, 0.114])
    return ssim_gray(a @ wts, b @ wts)


def pairs_from_dirs(test_dir, ref_dir):
    names = sorted(n for n in os.listdir(test_dir) if n.startswith("view_") and n.endswith(".png"))
    if not names:
        raise ValueError(f"{test_dir}: no view_*.png images")
    pairs = []
    for n in names:
        ref = os.path.join(ref_dir, n)
        if not os.path.exists(ref):
            raise ValueError(f"{ref}: missing (test image {os.path.join(test_dir, n)} has no reference)")
        pairs.append((os.path.join(test_dir, n), ref))
    ref_names = {n for n in os.listdir(ref_dir) if n.startswith("view_") and n.endswith(".png")}
    extra = sorted(ref_names - set(names))
    if extra:
        raise ValueError(f"{test_dir}: missing {extra[0]} (present in {ref_dir})")
    return pairs


def fmt(v):
    return "inf" if math.isinf(v) else f"{v:.4f}"


def main():
    ap = argparse.ArgumentParser(description="PSNR (RGB over black, peak 1) and SSIM between PNG pairs")
    ap.add_argument("paths", nargs="+", help="TEST_DIR REF_DIR, or with --pairs: TEST REF ...")
    ap.add_argument("--pairs", action="store_true", help="paths are TEST REF file pairs")
    ap.add_argument("--label", default="all", help="label of the summary line")
    ap.add_argument("--quiet", action="store_true", help="print only the summary line")
    ap.add_argument("--ssim-channels", choices=["luma", "rgb"], default="luma")
    ap.add_argument("--json", help="also write per-pair and summary numbers to this file")
    args = ap.parse_args()
    try:
        if args.pairs:
            if len(args.paths) % 2:
                raise ValueError("--pairs needs an even number of paths (TEST REF ...)")
            pairs = list(zip(args.paths[0::2], args.paths[1::2]))
        else:
            if len(args.paths) != 2:
                raise ValueError("expected TEST_DIR REF_DIR (or --pairs)")
            pairs = pairs_from_dirs(args.paths[0], args.paths[1])
        rows = []
        for test, ref in pairs:
            a = load_over_black(test)
            b = load_over_black(ref)
            if a.shape != b.shape:
                raise ValueError(f"{test}: size {a.shape[1]}x{a.shape[0]} differs from {ref} ({b.shape[1]}x{b.shape[0]})")
            rows.append((os.path.basename(test), psnr(a, b), ssim(a, b, args.ssim_channels)))
    except (ValueError, OSError) as err:
        print(f"quality_metrics.py: {err}", file=sys.stderr)
        return 1
    if not args.quiet:
        for name, p, s in rows:
            print(f"{name} psnr={fmt(p)} ssim={s:.5f}")
    ps = [r[1] for r in rows]
    ss = [r[2] for r in rows]
    summary = {
        "label": args.label, "n": len(rows),
        "psnr_mean": float(np.mean(ps)), "psnr_min": float(min(ps)),
        "ssim_mean": float(np.mean(ss)), "ssim_min": float(min(ss)),
    }
    print(f"{args.label} n={summary['n']} psnr_mean={fmt(summary['psnr_mean'])} psnr_min={fmt(summary['psnr_min'])} "
          f"ssim_mean={summary['ssim_mean']:.5f} ssim_min={summary['ssim_min']:.5f}")
    if args.json:
        def clean(v):
            return None if isinstance(v, float) and math.isinf(v) else v
        data = {"summary": {k: clean(v) for k, v in summary.items()},
                "pairs": [{"name": n, "psnr": clean(p), "ssim": s} for n, p, s in rows]}
        with open(args.json, "w") as f:
            json.dump(data, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
