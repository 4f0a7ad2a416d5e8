#!/usr/bin/python3
"""bench/resampling_limit.py: how well ANY renderer that resamples stored key images can match a
point-sampled ground truth, for one volume, TF and pair of resolutions (bench/quality_runtime.sh).

usage:
  resampling_limit.py cameras KEY_SIZE SIZE OUT_DIR [-n 6] [-phases 1] [-supersample S] < CAMERAS
      CAMERAS: `ibvr-bake inspect --json ASSET` (its "cameras") or a JSON list of cameras (a
      novel.json of bench/quality_runtime.sh). Picks n cameras spread over them (-n 0: all of them)
      and writes OUT_DIR/key.json (those cameras at (S * KEY_SIZE)^2) and OUT_DIR/shifted.json (the
      same cameras at SIZE^2, each -phases times, turned by a sub-pixel phase: shifted camera j by
      (fx, fy) SIZE-pixels right and up, (fx, fy) = ((j + 0.5) / m, frac(0.5 + j * 0.618034)) with
      m = n * phases, a lattice that covers the phases evenly; shifted camera j is key camera j % n).
  resampling_limit.py score KEY_SIZE SIZE KEY_TRUTH_DIR SHIFTED_TRUTH_DIR [-phases 1] [-supersample S]
                            [-filter F] [-downsample box|fit] [-per-view]
      Box-filters each key-camera truth image S x S down to KEY_SIZE^2 (as `ibvr-bake bake
      --supersample S` does; S = 1: as rendered; with -downsample fit, the least-squares fit for
      bilinear lookups, rounded to signed bytes, as `--downsample fit` stores it), looks it up with filter F (linear: bilinear, the
      default; cubic: Catmull-Rom, as IBVR_DRAW_CUBIC / `ibvr-render --filter cubic` do, clamped to
      [0, 1]) at the shifted cameras' pixel centres and prints "limit n=.. psnr_mean=.. psnr_min=.."
      against the shifted truth: per key camera the PSNR of its mean squared error over its phases,
      then the mean and minimum over the cameras. -per-view prints each camera's line first.
  resampling_limit.py antialias S IN_DIR OUT_DIR
      Box-filters every view_NNNN.png of IN_DIR (a truth rendered at S times the size) S x S down
      and writes it to OUT_DIR as 8-bit RGB over black: the antialiased truth. Scored against the
      point-sampled truth (bench/quality_metrics.py) it is what an ideal antialiased renderer
      would score; bench/quality_runtime.sh reports it and the light field against it.

Why: a novel view midway between key views samples every key view between its texels. Even with
perfect geometry (the same camera, turned by half a pixel) a bilinear lookup cannot recreate what a
point-sampled ray caster shows there when the image holds detail at the pixel scale (a sharp TF on
coarse voxels, CT grain): that detail aliases. This score is the light field's ceiling with key
views at KEY_SIZE, rendered at SIZE: if the light field is close to it, the remaining error is in
the sampling, not in the view interpolation, and only key views finer than the output lift it.
A novel view mixes phases across its image (parallax); the lattice of phases stands for that mix.
It is an estimate, not a bound: blending several key views at different phases can do a little
better than one view at one phase (measured: rings:6:2 on ct_head scores above it).
"""
import json
import math
import os
import sys

import numpy as np
from PIL import Image


def phase(j, n):
    return (j + 0.5) / n, (0.5 + j * 0.618034) % 1.0


def cameras(key_size, size, out_dir, n, supersample=1, phases=1):
    cams = json.load(sys.stdin)
    if isinstance(cams, dict):
        cams = cams.get("cameras", [])
    if not isinstance(cams, list) or not cams:
        sys.exit("resampling_limit.py: no cameras on stdin")
    if n <= 0:
        n = len(cams)
    pick = [cams[(k * len(cams)) // n] for k in range(min(n, len(cams)))]
    key, shifted = [], []
    for j in range(len(pick) * phases):
        c = pick[j % len(pick)]
        base = {"eye": c["eye"], "at": c["at"], "up": c["up"]}
        e, a, up = (np.asarray(c[k], float) for k in ("eye", "at", "up"))
        f = a - e
        dist = np.linalg.norm(f)
        f /= dist
        right = np.cross(f, up)
        right /= np.linalg.norm(right)
        upv = np.cross(right, f)
        if "fov_deg" in c:
            base["fov_deg"] = c["fov_deg"]
            pix = 2.0 * dist * math.tan(math.radians(c["fov_deg"]) / 2.0) / size
        else:
            base["ortho_height"] = c["ortho_height"]
            pix = c["ortho_height"] / size
        k = dict(base, width=key_size * supersample, height=key_size * supersample)
        s = dict(base, width=size, height=size)
        fx, fy = phase(j, len(pick) * phases)
        shift = pix * (fx * right + fy * upv)
        s["at"] = (a + shift).tolist()  # perspective: a turn that moves the image by (fx, fy) pixels
        if "fov_deg" not in c:
            s["eye"] = (e + shift).tolist()  # orthographic: move eye and target alike
        if j < len(pick):
            key.append(k)
        shifted.append(s)
    os.makedirs(out_dir, exist_ok=True)
    for name, v in (("key.json", key), ("shifted.json", shifted)):
        with open(os.path.join(out_dir, name), "w") as fp:
            json.dump(v, fp, indent=1)


def load(path):
    im = Image.open(path)
    if im.mode == "RGBA":
        rgba = np.asarray(im, float) / 255.0
        return rgba[..., :3] * rgba[..., 3:4]
    return np.asarray(im.convert("RGB"), float) / 255.0


def bilinear(img, ys, xs):
    """img sampled at texel coordinates (row ys, column xs; texel centres at integers), clamped."""
    h, w = img.shape[:2]
    y0 = np.floor(ys).astype(int)
    x0 = np.floor(xs).astype(int)
    fy = (ys - y0)[:, None, None]
    fx = (xs - x0)[None, :, None]
    yy0, yy1 = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    xx0, xx1 = np.clip(x0, 0, w - 1), np.clip(x0 + 1, 0, w - 1)
    top = (1 - fx) * img[yy0][:, xx0] + fx * img[yy0][:, xx1]
    bot = (1 - fx) * img[yy1][:, xx0] + fx * img[yy1][:, xx1]
    return (1 - fy) * top + fy * bot


def catmull_rom(img, ys, xs):
    """Catmull-Rom bicubic of img at texel coordinates (as bilinear), clamped to [0, 1]."""
    h, w = img.shape[:2]
    y0 = np.floor(ys).astype(int)
    x0 = np.floor(xs).astype(int)

    def weights(f):
        return [f * (-0.5 + f * (1.0 - 0.5 * f)), 1.0 + f * f * (-2.5 + 1.5 * f), f * (0.5 + f * (2.0 - 1.5 * f)),
                f * f * (-0.5 + 0.5 * f)]
    wy = weights(ys - y0)
    wx = weights(xs - x0)
    out = np.zeros((len(ys), len(xs), img.shape[2]))
    for b in range(4):
        rows = img[np.clip(y0 + b - 1, 0, h - 1)]
        acc = np.zeros_like(out)
        for a in range(4):
            acc += wx[a][None, :, None] * rows[:, np.clip(x0 + a - 1, 0, w - 1)]
        out += wy[b][:, None, None] * acc
    return np.clip(out, 0.0, 1.0)


def box_down(img, s):
    if s == 1:
        return img
    h, w = img.shape[0] // s, img.shape[1] // s
    return img[:h * s, :w * s].reshape(h, s, w, s, img.shape[2]).mean(axis=(1, 3))


def fit_down(img, s):
    """The texels whose bilinear interpolation is closest in least squares to img (s times finer), as
    `ibvr-bake bake --downsample fit` stores them (baker/src/bake/key_fit.cpp): x = P_y img P_x^T
    with P = (U^T U)^-1 U^T per axis, U the interpolation from texels to the fine pixels' centres
    (edge texels clamped); then rounded to signed bytes (s8 / 127) as the asset holds them."""
    def proj(k):
        u = np.zeros((s * k, k))
        c = (np.arange(s * k) + 0.5) / s - 0.5
        c0 = np.floor(c).astype(int)
        f = c - c0
        for r in range(s * k):
            u[r, np.clip(c0[r], 0, k - 1)] += 1 - f[r]
            u[r, np.clip(c0[r] + 1, 0, k - 1)] += f[r]
        return np.linalg.solve(u.T @ u, u.T)
    py, px = proj(img.shape[0] // s), proj(img.shape[1] // s)
    x = np.matmul(np.matmul(py, img.transpose(2, 0, 1)), px.T).transpose(1, 2, 0)
    return np.clip(np.round(x * 127.0), -127, 127) / 127.0


def score(key_size, size, key_dir, shifted_dir, supersample=1, filt="linear", phases=1, per_view=False,
          downsample="box"):
    i = np.arange(size, dtype=float)

    def count(folder):
        k = 0
        while os.path.exists(os.path.join(folder, "view_%04d.png" % k)):
            k += 1
        return k
    n = count(key_dir)
    if n == 0:
        sys.exit("resampling_limit.py: no view_NNNN.png in %s" % key_dir)
    if count(shifted_dir) < n * phases:
        sys.exit("resampling_limit.py: %s holds fewer than %d x %d views" % (shifted_dir, n, phases))
    keys = []
    for k in range(n):
        key = load(os.path.join(key_dir, "view_%04d.png" % k))
        if key.shape[:2] != (key_size * supersample, key_size * supersample):
            sys.exit("resampling_limit.py: view_%04d.png: unexpected key image size" % k)
        keys.append(fit_down(key, supersample) if downsample == "fit" and supersample > 1 else box_down(key, supersample))
    mse = np.zeros(n)
    for j in range(n * phases):
        # Output pixel centre (i + 0.5) / size, moved fx pixels right (+x) and fy up (-row), in key
        # texel coordinates (texel centre t at (t + 0.5) / key_size).
        fx, fy = phase(j, n * phases)
        xs = (i + 0.5 + fx) / size * key_size - 0.5
        ys = (i + 0.5 - fy) / size * key_size - 0.5
        ref = load(os.path.join(shifted_dir, "view_%04d.png" % j))
        if ref.shape[:2] != (size, size):
            sys.exit("resampling_limit.py: view_%04d.png: unexpected shifted image size" % j)
        key = keys[j % n]
        look = catmull_rom(key, ys, xs) if filt == "cubic" else np.clip(bilinear(key, ys, xs), 0.0, 1.0)
        mse[j % n] += float(np.mean((look - ref) ** 2)) / phases
    vals = [math.inf if m == 0 else 10.0 * math.log10(1.0 / m) for m in mse]
    if per_view:
        for k, v in enumerate(vals):
            print("view_%04d psnr=%.4f" % (k, v))
    print("limit n=%d psnr_mean=%.4f psnr_min=%.4f" % (len(vals), float(np.mean(vals)), min(vals)))


def antialias(s, in_dir, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    k = 0
    while os.path.exists(os.path.join(in_dir, "view_%04d.png" % k)):
        img = load(os.path.join(in_dir, "view_%04d.png" % k))
        if img.shape[0] % s or img.shape[1] % s:
            sys.exit("resampling_limit.py: view_%04d.png: %dx%d is not a multiple of %d" % (k, img.shape[1], img.shape[0], s))
        out = np.clip(np.rint(box_down(img, s) * 255.0), 0, 255).astype(np.uint8)
        Image.fromarray(out, "RGB").save(os.path.join(out_dir, "view_%04d.png" % k))
        k += 1
    if k == 0:
        sys.exit("resampling_limit.py: no view_NNNN.png in %s" % in_dir)


def options(rest, allowed):
    """-name value pairs, each name in allowed (a dict of defaults, converted by their type)."""
    out = dict(allowed)
    if len(rest) % 2:
        sys.exit(__doc__)
    for k in range(0, len(rest), 2):
        name = rest[k].lstrip("-")
        if name not in allowed:
            sys.exit("resampling_limit.py: unknown option %s\n%s" % (rest[k], __doc__))
        out[name] = type(allowed[name])(rest[k + 1])
    if out.get("phases", 1) < 1:
        sys.exit("resampling_limit.py: -phases must be >= 1")
    if out.get("supersample", 1) < 1 or out.get("filter", "linear") not in ("linear", "cubic"):
        sys.exit("resampling_limit.py: -supersample must be >= 1, -filter linear or cubic")
    if out.get("downsample", "box") not in ("box", "fit"):
        sys.exit("resampling_limit.py: -downsample box or fit")
    return out


def main():
    a = sys.argv[1:]
    if len(a) >= 4 and a[0] == "cameras":
        o = options(a[4:], {"n": 6, "phases": 1, "supersample": 1})
        cameras(int(a[1]), int(a[2]), a[3], o["n"], o["supersample"], o["phases"])
    elif len(a) >= 5 and a[0] == "score":
        rest = [x for x in a[5:] if x != "-per-view"]
        o = options(rest, {"phases": 1, "supersample": 1, "filter": "linear", "downsample": "box"})
        score(int(a[1]), int(a[2]), a[3], a[4], o["supersample"], o["filter"], o["phases"], len(rest) < len(a) - 5,
              o["downsample"])
    elif len(a) == 4 and a[0] == "antialias" and a[1].isdigit() and int(a[1]) >= 1:
        antialias(int(a[1]), a[2], a[3])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
