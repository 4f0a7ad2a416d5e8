#!/usr/bin/python3
"""Helpers for bench/compare_truth.sh: the test cases shared by ibvr and the peers.

  peer_cases.py center IN.nrrd OUT.nrrd
      Rewrites a volume as a raw NRRD with 'space directions' + 'space origin', its box centred
      on the world origin (docs/cli.md: the placement of a file without an origin), so that
      teem-miter (gage), VTK (vtk_render.py) and ibvr all put the voxels at the same world points.
  peer_cases.py upsample IN.nrrd OUT.nrrd
      Doubles a centred volume's resolution over the same box (N nodes -> 2N-1, the new nodes the
      trilinear interpolation of the old ones), for a ray-casting case twice as fine (bonsai 256^3
      -> 511^3) with the same content, TF and light field.
  peer_cases.py tf NAME OUT.txt
      Writes the transfer function NAME (phantom, ct_head, ct_chest, ct_tooth, bonsai) in the
      peers' text format ($IBVR_PEERS/tf.py); unshaded emission colour + opacity per ref.
  peer_cases.py view VOL.nrrd
      Prints "EYE AT UP" (9 numbers): a view of the box centre from direction (0.3, -1, 0.4),
      far enough that the box's bounding sphere fits a 30 degree field of view.
  peer_cases.py range VOL.nrrd
      Prints the value range "LO HI" (the range of miter's TF table).
"""
import math
import os
import sys

import numpy as np

PEERS = os.environ.get("IBVR_PEERS",
                       os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "peers"))
sys.path.insert(0, PEERS)
import nrrdio  # noqa: E402

# value r g b alpha (alpha at the reference step 'ref', world units)
TFS = {
    "phantom": None,  # $IBVR_PEERS/phantom_tf.txt
    "ct_head": ("ref 1.5", [(0, 0, 0, 0, 0), (700, 0.9, 0.6, 0.5, 0), (1000, 0.9, 0.6, 0.5, 0.02),
                            (1250, 0.9, 0.6, 0.5, 0.02), (1500, 1, 0.95, 0.85, 0.1), (2500, 1, 1, 0.95, 0.3),
                            (3926, 1, 1, 1, 0.5)]),
    "ct_chest": ("ref 1.4", [(0, 0, 0, 0, 0), (40, 0.8, 0.4, 0.3, 0), (80, 0.8, 0.4, 0.3, 0.02),
                             (130, 1, 0.3, 0.2, 0.08), (180, 1, 1, 0.9, 0.2), (255, 1, 1, 1, 0.4)]),
    "ct_tooth": ("ref 1", [(0, 0, 0, 0, 0), (100, 0.9, 0.8, 0.6, 0), (140, 0.9, 0.8, 0.6, 0.03),
                           (180, 1, 1, 0.9, 0.1), (255, 1, 1, 1, 0.4)]),
    "bonsai": ("ref 1", [(0, 0, 0, 0, 0), (35, 0.2, 0.8, 0.2, 0), (50, 0.2, 0.8, 0.2, 0.03),
                         (90, 0.3, 0.7, 0.2, 0.06), (120, 0.6, 0.4, 0.2, 0.15), (255, 0.9, 0.8, 0.7, 0.4)]),
}


def box(path):
    hdr = nrrdio.read_header(path)
    org, sp = nrrdio.volume_geometry(hdr)
    sizes = [int(s) for s in hdr["_axes"]["sizes"]][-3:]
    lo = np.array(org, dtype=np.float64)
    return lo, lo + (np.array(sizes) - 1) * np.array(sp)


def center(inp, out):
    arr, hdr = nrrdio.read(inp)
    _, sp = nrrdio.volume_geometry(hdr)
    sizes = arr.shape[::-1]
    origin = [-(n - 1) * s / 2.0 for n, s in zip(sizes, sp)]
    nrrdio.write(out, arr, space_dirs=[(sp[0], 0, 0), (0, sp[1], 0), (0, 0, sp[2])], space_origin=origin,
                 centers=["node"] * 3, kinds=["domain"] * 3,
                 comments=["bench/peer_cases.py: centred copy of " + os.path.basename(inp)])


def upsample(inp, out):
    arr, hdr = nrrdio.read(inp)
    org, sp = nrrdio.volume_geometry(hdr)
    src = arr.astype(np.float32)
    for axis in range(3):  # one axis at a time: old nodes at even indices, midpoints between
        n = src.shape[axis]
        shape = list(src.shape)
        shape[axis] = 2 * n - 1
        up = np.empty(shape, dtype=np.float32)
        even = [slice(None)] * 3
        odd = [slice(None)] * 3
        even[axis] = slice(0, None, 2)
        odd[axis] = slice(1, None, 2)
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis] = slice(0, n - 1)
        hi[axis] = slice(1, n)
        up[tuple(even)] = src
        up[tuple(odd)] = 0.5 * (src[tuple(lo)] + src[tuple(hi)])
        src = up
    if np.issubdtype(arr.dtype, np.integer):
        src = np.rint(src)
    half = [s / 2.0 for s in sp]
    nrrdio.write(out, src.astype(arr.dtype), space_dirs=[(half[0], 0, 0), (0, half[1], 0), (0, 0, half[2])],
                 space_origin=list(org), centers=["node"] * 3, kinds=["domain"] * 3,
                 comments=["bench/peer_cases.py: twice the resolution of " + os.path.basename(inp)])


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "center":
        center(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "upsample":
        upsample(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "tf":
        name, out = sys.argv[2], sys.argv[3]
        if name == "phantom":
            with open(os.path.join(PEERS, "phantom_tf.txt")) as f, open(out, "w") as g:
                g.write(f.read())
            return
        ref, pts = TFS[name]
        with open(out, "w") as g:
            g.write("# bench/peer_cases.py: %s\n%s\n" % (name, ref))
            for p in pts:
                g.write(" ".join("%g" % x for x in p) + "\n")
    elif len(sys.argv) == 3 and sys.argv[1] == "view":
        lo, hi = box(sys.argv[2])
        c = (lo + hi) / 2
        r = np.linalg.norm(hi - lo) / 2
        d = np.array([0.3, -1.0, 0.4])
        d /= np.linalg.norm(d)
        eye = c + d * (1.05 * r / math.sin(math.radians(15)))
        print(" ".join("%.9g" % x for x in list(eye) + list(c) + [0, 0, 1]))
    elif len(sys.argv) == 3 and sys.argv[1] == "range":
        arr, _ = nrrdio.read(sys.argv[2])
        print("%.9g %.9g" % (float(arr.min()), float(arr.max())))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
