#!/usr/bin/python3
"""tests/volumes/write_vti.py: writes VTK XML image data (.vti) with VTK's own vtkXMLImageDataWriter
(Debian's python3-vtk9), for the .vti reader's tests (tests/baker/test_volume_vti.cpp) and its fuzz seeds.

  write_vti.py VOLUME.nrrd OUTDIR     every mode the reader supports, from a shared NRRD
  write_vti.py --corpus OUTDIR        small seeds for tests/corpus/vti (ok_*.vti and bad_*.vti)

The NRRD is read with a few lines of numpy (raw or gzip encoding, `sizes`, `spacings`, `space origin`);
a NRRD without an origin is placed as ibvr places it (box centred on the world origin), so each .vti
carries the exact placement ibvr gives the NRRD and the test can ask for identical voxels and images.
Files written (OUTDIR/NAME.vti): see MODES below; each line of OUTDIR/modes.txt is "NAME expectation".
Run it with /usr/bin/python3 (the pyenv python3 first on PATH lacks vtk).
"""
import gzip
import os
import sys

import numpy as np
import vtk
from vtk.util import numpy_support

NRRD_TYPES = {
    "int8": np.int8, "signed char": np.int8, "uint8": np.uint8, "uchar": np.uint8, "unsigned char": np.uint8,
    "int16": np.int16, "short": np.int16, "uint16": np.uint16, "ushort": np.uint16, "unsigned short": np.uint16,
    "int32": np.int32, "int": np.int32, "uint32": np.uint32, "uint": np.uint32, "float": np.float32,
    "double": np.float64,
}


def read_nrrd(path):
    """(array z,y,x; spacing (sx,sy,sz); origin) of an attached raw or gzip NRRD with `spacings`."""
    data = open(path, "rb").read()
    end = data.index(b"\n\n")
    fields = {}
    for line in data[:end].decode("latin-1").split("\n")[1:]:
        if line.startswith("#") or ":" not in line:
            continue
        key, value = line.split(":", 1)
        fields[key.strip()] = value.strip().lstrip("=").strip()
    payload = data[end + 2:]
    if fields.get("encoding") == "gzip":
        payload = gzip.decompress(payload)
    elif fields.get("encoding") != "raw":
        raise SystemExit(path + ": only raw and gzip NRRDs are read here")
    dtype = np.dtype(NRRD_TYPES[fields["type"]])
    if fields.get("endian", "little") == "big":
        dtype = dtype.newbyteorder(">")
    sizes = [int(s) for s in fields["sizes"].split()]
    spacing = [float(s) for s in fields.get("spacings", "1 1 1").split()]
    arr = np.frombuffer(payload, dtype=dtype, count=sizes[0] * sizes[1] * sizes[2]).reshape(sizes[::-1])
    arr = arr.astype(dtype.newbyteorder("=")).copy()
    if "space origin" in fields:
        origin = [float(v) for v in fields["space origin"].strip("()").split(",")]
    else:  # ibvr: the box centred on the world origin (volume.h)
        origin = [-0.5 * (n - 1) * s for n, s in zip(sizes, spacing)]
    return arr, spacing, origin


def image(arr, spacing, origin, extent_start=(0, 0, 0), name="density", direction=None, active=True, units=None):
    nz, ny, nx = arr.shape
    img = vtk.vtkImageData()
    x0, y0, z0 = extent_start
    img.SetExtent(x0, x0 + nx - 1, y0, y0 + ny - 1, z0, z0 + nz - 1)
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    if direction is not None:
        img.SetDirectionMatrix(*direction)
    a = numpy_support.numpy_to_vtk(arr.ravel(), deep=1)
    a.SetName(name)
    if units:  # VTK then writes an <InformationKey> element after the array's data
        a.GetInformation().Set(vtk.vtkDataArray.UNITS_LABEL(), units)
    if active:
        img.GetPointData().SetScalars(a)
    else:
        img.GetPointData().AddArray(a)
    return img


def write(img, path, mode="Binary", compressor=None, encode=True, header64=False, big_endian=False, block=None):
    w = vtk.vtkXMLImageDataWriter()
    w.SetFileName(path)
    w.SetInputData(img)
    getattr(w, "SetDataModeTo" + mode)()
    {None: w.SetCompressorTypeToNone, "zlib": w.SetCompressorTypeToZLib, "lz4": w.SetCompressorTypeToLZ4,
     "lzma": w.SetCompressorTypeToLZMA}[compressor]()
    w.SetEncodeAppendedData(encode)
    if header64:
        w.SetHeaderTypeToUInt64()
    if big_endian:
        w.SetByteOrderToBigEndian()
    if block:
        w.SetBlockSize(block)
    if w.Write() != 1:
        raise SystemExit(path + ": vtkXMLImageDataWriter failed")


# name -> (writer arguments); every one of these must load as the NRRD does.
MODES = {
    "ascii": dict(mode="Ascii"),
    "binary": dict(mode="Binary"),
    "binary_zlib": dict(mode="Binary", compressor="zlib"),
    "binary_lz4": dict(mode="Binary", compressor="lz4"),
    "binary_zlib_blocks": dict(mode="Binary", compressor="zlib", block=1000),
    "binary_lz4_blocks": dict(mode="Binary", compressor="lz4", block=992),
    "appended_raw": dict(mode="Appended", encode=False),
    "appended_raw_zlib": dict(mode="Appended", compressor="zlib", encode=False),
    "appended_raw_lz4": dict(mode="Appended", compressor="lz4", encode=False, block=4096),
    "appended_base64": dict(mode="Appended", encode=True),
    "appended_base64_zlib": dict(mode="Appended", compressor="zlib", encode=True, block=1008),
    "appended_base64_lz4": dict(mode="Appended", compressor="lz4", encode=True),
    "header64_binary_zlib": dict(mode="Binary", compressor="zlib", header64=True, block=5000),
    "header64_appended_raw": dict(mode="Appended", encode=False, header64=True),
    "bigendian_binary": dict(mode="Binary", big_endian=True),
    "bigendian_appended_raw_zlib": dict(mode="Appended", compressor="zlib", encode=False, big_endian=True),
    "bigendian_header64_base64_lz4": dict(mode="Appended", compressor="lz4", encode=True, big_endian=True,
                                          header64=True, block=3000),
}


def write_all(nrrd, out):
    os.makedirs(out, exist_ok=True)
    arr, spacing, origin = read_nrrd(nrrd)
    modes = []
    for name, kw in MODES.items():
        write(image(arr, spacing, origin), os.path.join(out, name + ".vti"), **kw)
        modes.append(name + " same")
    # An <InformationKey> child after the data (inline binary and ascii).
    write(image(arr, spacing, origin, units="HU"), os.path.join(out, "information_key.vti"), mode="Binary",
          compressor="zlib")
    modes.append("information_key same")
    write(image(arr, spacing, origin, units="HU"), os.path.join(out, "information_key_ascii.vti"), mode="Ascii")
    modes.append("information_key_ascii same")
    # An extent that does not start at 0: the origin moves back so the points stay where they were.
    start = (5, -3, 10)
    shifted = [o - s * k for o, s, k in zip(origin, spacing, start)]
    write(image(arr, spacing, shifted, extent_start=start), os.path.join(out, "extent_offset.vti"),
          mode="Appended", compressor="zlib", encode=False)
    modes.append("extent_offset near")
    # A flipped x axis (Direction -1 on x): the data reversed along x, the origin at the far end.
    nx = arr.shape[2]
    flipped_origin = [origin[0] + (nx - 1) * spacing[0], origin[1], origin[2]]
    write(image(arr[:, :, ::-1], spacing, flipped_origin, direction=(-1, 0, 0, 0, 1, 0, 0, 0, 1)),
          os.path.join(out, "direction_flip_x.vti"), mode="Binary", compressor="zlib")
    modes.append("direction_flip_x near")
    # File axis 0 along world y and file axis 1 along world x (a permutation).
    permuted = np.ascontiguousarray(arr.transpose(0, 2, 1))  # (z, x, y): file axis 0 = world y
    write(image(permuted, (spacing[1], spacing[0], spacing[2]), origin, direction=(0, 1, 0, 1, 0, 0, 0, 0, 1)),
          os.path.join(out, "direction_swap_xy.vti"), mode="Appended", encode=False)
    modes.append("direction_swap_xy near")
    # Two point arrays: the active scalars and a Float32 "double" of it.
    img = image(arr, spacing, origin)
    twice = numpy_support.numpy_to_vtk((arr.astype(np.float32) * 2).ravel(), deep=1)
    twice.SetName("twice")
    img.GetPointData().AddArray(twice)
    write(img, os.path.join(out, "two_arrays.vti"), mode="Appended", compressor="lz4", encode=False)
    modes.append("two_arrays same")
    # Two point arrays and no active scalars: --array must choose.
    img = image(arr, spacing, origin, active=False)
    img.GetPointData().AddArray(twice)
    write(img, os.path.join(out, "two_arrays_no_scalars.vti"), mode="Binary", compressor="zlib")
    modes.append("two_arrays_no_scalars refused")
    # Refused: an oblique direction, LZMA, cell data only.
    c, s = np.cos(0.3), np.sin(0.3)
    write(image(arr, spacing, origin, direction=(c, -s, 0, s, c, 0, 0, 0, 1)),
          os.path.join(out, "oblique.vti"), mode="Binary")
    modes.append("oblique refused")
    write(image(arr, spacing, origin), os.path.join(out, "lzma.vti"), mode="Binary", compressor="lzma")
    modes.append("lzma refused")
    cells = vtk.vtkImageData()
    cells.SetDimensions(arr.shape[2] + 1, arr.shape[1] + 1, arr.shape[0] + 1)
    ca = numpy_support.numpy_to_vtk(arr.ravel(), deep=1)
    ca.SetName("cells")
    cells.GetCellData().SetScalars(ca)
    write(cells, os.path.join(out, "cell_data.vti"), mode="Binary")
    modes.append("cell_data refused")
    with open(os.path.join(out, "modes.txt"), "w") as f:
        f.write("\n".join(modes) + "\n")


def write_corpus(out):
    """Small VTK-written seeds of each mode (ok_*) and hand-broken copies (bad_*)."""
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(7)
    arr16 = (rng.integers(-1000, 3000, size=(3, 4, 5))).astype(np.int16)
    arr8 = (rng.integers(0, 255, size=(2, 3, 4))).astype(np.uint8)
    arrf = rng.random((2, 2, 3)).astype(np.float32)
    sp, org = (0.5, 1.0, 2.0), (1.0, -2.0, 3.0)
    seeds = {
        "ok_ascii_int16": (arr16, dict(mode="Ascii")),
        "ok_binary_uint8": (arr8, dict(mode="Binary")),
        "ok_binary_zlib_blocks": (arr16, dict(mode="Binary", compressor="zlib", block=32)),
        "ok_binary_lz4": (arr16, dict(mode="Binary", compressor="lz4")),
        "ok_appended_raw_float": (arrf, dict(mode="Appended", encode=False)),
        "ok_appended_raw_lz4_be64": (arr16, dict(mode="Appended", compressor="lz4", encode=False, big_endian=True,
                                                 header64=True, block=40)),
        "ok_appended_base64_zlib": (arr16, dict(mode="Appended", compressor="zlib", encode=True, block=48)),
    }
    for name, (arr, kw) in seeds.items():
        write(image(arr, sp, org), os.path.join(out, name + ".vti"), **kw)
    write(image(arr8, sp, org, extent_start=(2, -1, 7), direction=(1, 0, 0, 0, -1, 0, 0, 0, 1)),
          os.path.join(out, "ok_extent_flip_y.vti"), mode="Binary", compressor="zlib")

    def edit(src, dst, old, new):
        text = open(os.path.join(out, src), "rb").read()
        assert old in text, (src, old)
        open(os.path.join(out, dst), "wb").write(text.replace(old, new, 1))

    full = open(os.path.join(out, "ok_binary_zlib_blocks.vti"), "rb").read()
    open(os.path.join(out, "bad_truncated.vti"), "wb").write(full[: len(full) * 2 // 3])
    text = open(os.path.join(out, "ok_binary_uint8.vti"), "rb").read()
    i = text.index(b'RangeMax="')
    j = text.index(b">", i) + 1
    while text[j:j + 1].isspace():
        j += 1
    open(os.path.join(out, "bad_base64.vti"), "wb").write(text[:j + 3] + b"*" + text[j + 4:])
    edit("ok_binary_uint8.vti", "bad_huge_extent.vti", b'WholeExtent="0 3 0 2 0 1"', b'WholeExtent="0 2000000 0 2000000 0 2000000"')
    edit("ok_binary_uint8.vti", "bad_missing_array.vti", b'Scalars="density"', b'Scalars="nothere"')
    edit("ok_binary_uint8.vti", "bad_oblique.vti", b'Direction="1 0 0 0 1 0 0 0 1"',
         b'Direction="0.8 -0.6 0 0.6 0.8 0 0 0 1"')
    edit("ok_binary_uint8.vti", "bad_lzma.vti", b'header_type="UInt32"',
         b'header_type="UInt32" compressor="vtkLZMADataCompressor"')
    edit("ok_binary_uint8.vti", "bad_type_int64.vti", b'type="UInt8"', b'type="Int64"')
    edit("ok_binary_uint8.vti", "bad_vector.vti", b'type="UInt8"', b'type="UInt8" NumberOfComponents="3"')
    edit("ok_binary_uint8.vti", "bad_doctype.vti", b'<VTKFile', b'<!DOCTYPE x [<!ENTITY a "aaaa">]>\n<VTKFile')


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--corpus":
        write_corpus(sys.argv[2])
    elif len(sys.argv) == 3:
        write_all(sys.argv[1], sys.argv[2])
    else:
        raise SystemExit(__doc__)
