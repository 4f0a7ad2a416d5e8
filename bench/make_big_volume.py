#!/usr/bin/env python3
"""bench/make_big_volume.py: writes a large volume slab by slab, for the out-of-core benchmark of
issue 18 (a generator, not data: nothing it writes is committed).

    /usr/bin/python3 bench/make_big_volume.py SOURCE.nrrd OUT.nhdr [--size 2048x2048x1024]

SOURCE is an attached-header NRRD (raw or gzip; int8..uint16, float), e.g. a shared CT from
$IBVR_DATA/volumes. It is resampled trilinearly (node-centred: the first and last nodes of each axis
map onto each other, so the world box is the source's) to SIZE and written as int16 little-endian
into OUT.raw beside the detached header OUT.nhdr, one z slab at a time: memory stays at the source
plus one slab whatever SIZE is (2048x2048x1024 int16 is 8 GiB on disk). uint8 sources are scaled to
[0, 4080] (x16) so the int16 range carries the same shape; others keep their values (clamped to
int16). Spacing is chosen so the box matches the source's. Needs numpy (Debian python3-numpy).
"""
import argparse
import gzip
import os
import sys

import numpy as np

DTYPES = {"int8": "i1", "uint8": "u1", "uchar": "u1", "unsigned char": "u1", "int16": "<i2", "short": "<i2",
          "uint16": "<u2", "ushort": "<u2", "unsigned short": "<u2", "float": "<f4"}


def read_nrrd(path):
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"\n\n")
    if not data.startswith(b"NRRD") or end < 0:
        sys.exit(f"{path}: not an attached-header NRRD")
    fields = {}
    for line in data[:end].decode("latin-1").splitlines()[1:]:
        if line.startswith("#") or ":" not in line:
            continue
        key, value = line.split(":", 1)
        fields[key.strip().lower()] = value.strip()
    sizes = [int(s) for s in fields["sizes"].split()]
    if len(sizes) != 3:
        sys.exit(f"{path}: sizes: need 3 axes, got {len(sizes)}")
    kind = fields["type"].lower()
    if kind not in DTYPES:
        sys.exit(f"{path}: type: {kind} not supported here")
    if fields.get("endian", "little") != "little" and DTYPES[kind].startswith("<"):
        sys.exit(f"{path}: endian: only little")
    payload = data[end + 2:]
    encoding = fields.get("encoding", "raw")
    if encoding in ("gzip", "gz"):
        payload = gzip.decompress(payload)
    elif encoding != "raw":
        sys.exit(f"{path}: encoding: {encoding} not supported here")
    spacing = [float(s) for s in fields.get("spacings", "1 1 1").split()]
    grid = np.frombuffer(payload, dtype=DTYPES[kind], count=sizes[0] * sizes[1] * sizes[2])
    return grid.reshape(sizes[2], sizes[1], sizes[0]).astype(np.float32), spacing, kind


def axis_weights(n_out, n_in):
    """Source index and weight per output node (node-centred, ends onto ends)."""
    x = np.linspace(0.0, n_in - 1.0, n_out) if n_out > 1 else np.zeros(1)
    i0 = np.minimum(np.floor(x).astype(np.int64), n_in - 2) if n_in > 1 else np.zeros(n_out, np.int64)
    return i0, (x - i0).astype(np.float32)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source")
    ap.add_argument("out", help="OUT.nhdr (OUT.raw is written beside it)")
    ap.add_argument("--size", default="2048x2048x1024")
    a = ap.parse_args()
    nx, ny, nz = (int(s) for s in a.size.split("x"))
    src, spacing, kind = read_nrrd(a.source)
    sz, sy, sx = src.shape
    scale = 16.0 if kind in ("uint8", "uchar", "unsigned char") else 1.0
    ix, wx = axis_weights(nx, sx)
    iy, wy = axis_weights(ny, sy)
    iz, wz = axis_weights(nz, sz)
    out_spacing = [spacing[0] * (sx - 1) / max(nx - 1, 1), spacing[1] * (sy - 1) / max(ny - 1, 1),
                   spacing[2] * (sz - 1) / max(nz - 1, 1)]
    raw_path = os.path.splitext(a.out)[0] + ".raw"
    tmp = raw_path + ".part"
    # In-plane resampling of the two source planes a z slab needs, cached between slabs.
    cache = {}

    def plane(k):
        if k not in cache:
            if len(cache) >= 4:
                cache.clear()
            p = src[k]
            rows = p[iy] * (1 - wy)[:, None] + p[np.minimum(iy + 1, sy - 1)] * wy[:, None]
            cache[k] = rows[:, ix] * (1 - wx)[None, :] + rows[:, np.minimum(ix + 1, sx - 1)] * wx[None, :]
        return cache[k]

    with open(tmp, "wb") as f:
        for z in range(nz):
            k, w = int(iz[z]), float(wz[z])
            slab = plane(k) * (1 - w) + plane(min(k + 1, sz - 1)) * w
            f.write(np.clip(np.rint(slab * scale), -32768, 32767).astype("<i2").tobytes())
            if sys.stderr.isatty() and (z % 16 == 0 or z == nz - 1):
                sys.stderr.write(f"\rmake_big_volume: slab {z + 1}/{nz}")
    os.replace(tmp, raw_path)
    with open(a.out, "w") as h:
        h.write("NRRD0004\n# bench/make_big_volume.py: " + os.path.basename(a.source) + f" resampled to {a.size}\n")
        h.write(f"type: int16\ndimension: 3\nsizes: {nx} {ny} {nz}\n")
        h.write("spacings: %.9g %.9g %.9g\n" % tuple(out_spacing))
        h.write(f"endian: little\nencoding: raw\ndata file: {os.path.basename(raw_path)}\n")
    gib = nx * ny * nz * 2 / 2**30
    sys.stderr.write(f"\nmake_big_volume: {a.out} + {raw_path}: {nx}x{ny}x{nz} int16, {gib:.2f} GiB\n")


if __name__ == "__main__":
    main()
