#!/usr/bin/python3
"""bench/quality_error_image.py: the error images of bench/quality_runtime.sh runs, side by side.

usage: quality_error_image.py OUT.png BASE_DIR OTHER_DIR CASE [CASE ...] [-label-base TEXT] [-label-other TEXT]

BASE_DIR and OTHER_DIR are two `quality_runtime.sh -keep -dir` runs of the same cases (e.g. the
defaults and `-supersample 2 -filter cubic`); CASE is a case directory name in both (e.g.
ct_head_s4_iso). Per case, one row at its worst novel view in OTHER_DIR (metrics.json): the truth,
|light field - truth| x 4 of BASE_DIR and of OTHER_DIR, each titled with its PSNR. RGB over black,
as the metrics compare them.
"""
import json
import os
import sys

import numpy as np
from PIL import Image, ImageDraw

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import resampling_limit as rl  # noqa: E402  (load: RGB over black in [0, 1])


def psnr_of(metrics, name):
    for p in metrics["pairs"]:
        if p["name"] == name:
            return p["psnr"]
    sys.exit("quality_error_image.py: %s not in metrics.json" % name)


def main():
    args, labels = [], {"-label-base": "base", "-label-other": "other"}
    a = sys.argv[1:]
    while a:
        if a[0] in labels and len(a) > 1:
            labels[a[0]] = a[1]
            a = a[2:]
        else:
            args.append(a.pop(0))
    if len(args) < 4:
        sys.exit(__doc__)
    out, base, other, cases = args[0], args[1], args[2], args[3:]
    rows, titles = [], []
    for case in cases:
        with open(os.path.join(other, case, "metrics.json")) as f:
            mo = json.load(f)
        with open(os.path.join(base, case, "metrics.json")) as f:
            mb = json.load(f)
        worst = min(mo["pairs"], key=lambda p: p["psnr"])["name"]
        truth = rl.load(os.path.join(other, case, "truth", worst))
        lb = rl.load(os.path.join(base, case, "lf", worst))
        lo = rl.load(os.path.join(other, case, "lf", worst))
        if truth.shape != lb.shape or truth.shape != lo.shape:
            sys.exit("quality_error_image.py: %s: the runs' images differ in size" % case)
        rows.append(np.concatenate([truth, np.clip(np.abs(lb - truth) * 4, 0, 1),
                                    np.clip(np.abs(lo - truth) * 4, 0, 1)], axis=1))
        titles.append(("%s %s: truth" % (case, worst[:-4]),
                       "|error| x4, %s: %.2f dB" % (labels["-label-base"], psnr_of(mb, worst)),
                       "|error| x4, %s: %.2f dB" % (labels["-label-other"], psnr_of(mo, worst))))
    img = Image.fromarray((np.concatenate(rows, axis=0) * 255).round().astype(np.uint8))
    draw = ImageDraw.Draw(img)
    h, w = rows[0].shape[0], rows[0].shape[1] // 3
    for i, t in enumerate(titles):
        for j, text in enumerate(t):
            draw.text((4 + j * w, 4 + i * h), text, fill=(255, 255, 255))
    img.save(out, optimize=True)


if __name__ == "__main__":
    main()
