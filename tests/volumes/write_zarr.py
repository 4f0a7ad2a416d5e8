#!/usr/bin/python3
"""tests/volumes/write_zarr.py: writes OME-Zarr (NGFF 0.4, Zarr v2) copies of shared NRRD volumes with the
reference writer (Debian's python3-zarr 2.13 and numcodecs), for the reader's tests
(tests/baker/test_volume_zarr.cpp, tests/cli/test_cli_zarr.cpp).

    /usr/bin/python3 tests/volumes/write_zarr.py --out DIR CT_INT16.nrrd UINT8.nrrd

Every image holds the NRRD's voxels exactly and is placed as ibvr places the NRRD (a NRRD without an
origin is centred on the world origin: translation = -(N-1)*spacing/2), so the reader must give the
same dims, spacing, origin, values and rendered bytes. Written per input (STEM = the NRRD's name):
  STEM_zlib.zarr STEM_gzip.zarr STEM_zstd.zarr STEM_raw.zarr  compressors zlib, gzip, zstd, none;
                                        chunks that do not divide the shape
  STEM_blosc_lz4.zarr (byte shuffle)  STEM_blosc_zstd.zarr (bit shuffle)
  STEM_nested.zarr     dimension_separator "/"
  STEM_msxform.zarr    the placement in the multiscales-level coordinateTransformations
  STEM_be.zarr         big-endian dtype (">i2" for int16 input)
  STEM_tczyx.zarr      axes t, c, z, y, x with t and c of size 1
  STEM_levels.zarr     two levels: 0 full, 1 = every second voxel per axis (scale doubled, same translation)
  STEM_sparse.zarr     write_empty_chunks=False with the fill value the volume holds most: chunks
                       holding only that value are not written (the script checks some are missing)
The last line printed is a JSON summary (missing chunk counts per sparse image).
"""
import argparse
import gzip
import json
import os
import sys

import numcodecs
import numpy as np
import zarr


def read_nrrd(path):
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.index(b"\n\n")
    fields = {}
    for line in raw[:end].decode("ascii").splitlines()[1:]:
        if line.startswith("#") or ":" not in line:
            continue
        key, value = line.split(":", 1)
        fields[key.strip()] = value.strip()
    payload = raw[end + 2:]
    if fields.get("encoding", "raw") == "gzip":
        payload = gzip.decompress(payload)
    elif fields.get("encoding", "raw") != "raw":
        raise SystemExit(path + ": encoding " + fields["encoding"] + " not handled by this script")
    types = {"int16": "i2", "uint8": "u1", "int8": "i1", "uint16": "u2", "float": "f4", "int32": "i4"}
    order = ">" if fields.get("endian", "little") == "big" else "<"
    dtype = np.dtype(order + types[fields["type"]])
    sizes = [int(s) for s in fields["sizes"].split()]
    spacing = [float(s) for s in fields["spacings"].split()]
    if "space origin" in fields or "space directions" in fields:
        raise SystemExit(path + ": only NRRDs placed by spacings are handled")
    data = np.frombuffer(payload, dtype=dtype).reshape(sizes[::-1]).astype(dtype.newbyteorder("<"))
    # ibvr centres a NRRD without an origin: origin = -0.5 * |(N-1) * spacing| (volume_decode.cpp).
    origin = [-0.5 * abs((n - 1) * s) for n, s in zip(sizes, spacing)]
    return data, spacing, origin  # data is (z, y, x); spacing/origin are x, y, z


def ngff_attrs(axes, levels, ms_transforms=None):
    ms = {
        "version": "0.4",
        "name": "image",
        "axes": axes,
        "datasets": [{"path": path, "coordinateTransformations": transforms} for path, transforms in levels],
    }
    if ms_transforms:
        ms["coordinateTransformations"] = ms_transforms
    return {"multiscales": [ms]}


SPACE = [{"name": "z", "type": "space", "unit": "millimeter"},
         {"name": "y", "type": "space", "unit": "millimeter"},
         {"name": "x", "type": "space", "unit": "millimeter"}]


def zyx(v):
    return [v[2], v[1], v[0]]


def place(spacing, origin, lead=0):
    return [{"type": "scale", "scale": [1.0] * lead + zyx(spacing)},
            {"type": "translation", "translation": [0.0] * lead + zyx(origin)}]


def write(path, data, spacing, origin, chunks, compressor, **kw):
    root = zarr.open_group(path, mode="w")
    root.create_dataset("0", data=data, chunks=chunks, compressor=compressor, **kw)
    root.attrs.put(ngff_attrs(SPACE, [("0", place(spacing, origin))]))


def count_chunks(array):
    n = 1
    for s, c in zip(array.shape, array.chunks):
        n *= -(-s // c)
    return n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("nrrd", nargs="+")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    summary = {}
    for nrrd in args.nrrd:
        data, spacing, origin = read_nrrd(nrrd)
        stem = os.path.join(args.out, os.path.basename(nrrd).rsplit(".", 1)[0])
        odd = tuple(max(2, (n + 2) // 3) for n in data.shape)  # never divides the shape evenly
        if any(n % c == 0 for n, c in zip(data.shape, odd)):
            odd = tuple(c + 1 for c in odd)
        write(stem + "_zlib.zarr", data, spacing, origin, odd, numcodecs.Zlib(level=6))
        write(stem + "_gzip.zarr", data, spacing, origin, (16, 30, 50), numcodecs.GZip(level=5))
        write(stem + "_zstd.zarr", data, spacing, origin, odd, numcodecs.Zstd(level=3))
        write(stem + "_raw.zarr", data, spacing, origin, (32, 32, 32), None)
        write(stem + "_blosc_lz4.zarr", data, spacing, origin, odd,
              numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE))
        write(stem + "_blosc_zstd.zarr", data, spacing, origin, (20, 20, 20),
              numcodecs.Blosc(cname="zstd", clevel=3, shuffle=numcodecs.Blosc.BITSHUFFLE))
        write(stem + "_nested.zarr", data, spacing, origin, odd, numcodecs.Zstd(level=1), dimension_separator="/")
        write(stem + "_be.zarr", data.astype(data.dtype.newbyteorder(">")), spacing, origin, odd,
              numcodecs.Zlib(level=1))
        # The placement at the multiscales level: dataset scale 1, then the image's scale and translation.
        root = zarr.open_group(stem + "_msxform.zarr", mode="w")
        root.create_dataset("0", data=data, chunks=odd, compressor=numcodecs.Zstd(level=1))
        root.attrs.put(ngff_attrs(SPACE, [("0", [{"type": "scale", "scale": [1.0, 1.0, 1.0]}])],
                                  place(spacing, origin)))
        # t and c axes of size 1.
        root = zarr.open_group(stem + "_tczyx.zarr", mode="w")
        root.create_dataset("0", data=data[np.newaxis, np.newaxis], chunks=(1, 1) + odd,
                            compressor=numcodecs.Blosc(cname="lz4", shuffle=numcodecs.Blosc.SHUFFLE))
        axes = [{"name": "t", "type": "time", "unit": "second"}, {"name": "c", "type": "channel"}] + SPACE
        root.attrs.put(ngff_attrs(axes, [("0", place(spacing, origin, lead=2))]))
        # Two levels; level 1 keeps every second voxel, so voxel 0 stays where it is.
        root = zarr.open_group(stem + "_levels.zarr", mode="w")
        root.create_dataset("0", data=data, chunks=odd, compressor=numcodecs.Zstd(level=1))
        root.create_dataset("1", data=data[::2, ::2, ::2], chunks=(16, 16, 16), compressor=numcodecs.Zstd(level=1))
        root.attrs.put(ngff_attrs(SPACE, [("0", place(spacing, origin)),
                                          ("1", place([2 * s for s in spacing], origin))]))
        # Chunks holding only the fill value are not written.
        values, counts = np.unique(data, return_counts=True)
        fill = values[np.argmax(counts)].item()
        for chunks in ((6, 6, 6), (4, 4, 4), (2, 3, 4)):  # the largest chunks some of which hold only `fill`
            root = zarr.open_group(stem + "_sparse.zarr", mode="w")
            arr = root.create_dataset("0", data=data, chunks=chunks, compressor=numcodecs.Zlib(level=1),
                                      fill_value=fill, write_empty_chunks=False)
            root.attrs.put(ngff_attrs(SPACE, [("0", place(spacing, origin))]))
            missing = count_chunks(arr) - arr.nchunks_initialized
            if missing > 0:
                break
        if missing <= 0:
            raise SystemExit(stem + "_sparse.zarr: every chunk was written; the test needs missing ones")
        summary[os.path.basename(stem) + "_sparse.zarr"] = {"fill_value": fill, "missing_chunks": missing,
                                                            "chunks": count_chunks(arr)}
    print(json.dumps(summary))


if __name__ == "__main__":
    sys.exit(main())
