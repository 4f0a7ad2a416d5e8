#!/usr/bin/env python3
"""Regenerates the seed corpora of fuzz/fuzz_volume_header.cpp and fuzz/fuzz_tf.cpp:
tests/corpus/{nrrd,mhd,nifti,tf}/. Seeds named ok_* must parse and bad_* must be refused
(tests/baker/test_corpus_volume.cpp checks both); they are small on purpose (libFuzzer mutates them).

usage: tests/corpus/nrrd/make_seeds.py      (python3 standard library only; deterministic output)
"""
import gzip
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def put(corpus, name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(ROOT, corpus, name), "wb") as f:
        f.write(data)


def gz(data):
    # mtime=0 keeps the bytes identical from run to run.
    return gzip.compress(data, compresslevel=6, mtime=0)


def grid(fmt, n=(3, 4, 2), f=lambda i, j, k: i + 3 * j + 7 * k):
    nx, ny, nz = n
    vals = [f(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
    return struct.pack(fmt[0] + fmt[1] * len(vals), *vals)


def nrrd(fields, body):
    return ("NRRD0004\n" + "".join("%s: %s\n" % kv for kv in fields) + "\n").encode() + body


# ---- NRRD -----------------------------------------------------------------------------------------
base = [("type", "uint8"), ("dimension", "3"), ("sizes", "3 4 2")]
u8 = grid("<B")
put("nrrd", "ok_raw_uint8.nrrd", nrrd(base + [("encoding", "raw")], u8))
put("nrrd", "ok_gzip_int16_be.nrrd",
    nrrd([("type", "short"), ("dimension", "3"), ("sizes", "3 4 2"), ("endian", "big"), ("encoding", "gzip"),
          ("space", "RAS"), ("space directions", "(0.5,0,0) (0,1,0) (0,0,2)"), ("space origin", "(1,2,3)")],
         gz(grid(">h", f=lambda i, j, k: i - 3 * j + 100 * k))))
put("nrrd", "ok_ascii_float.nrrd",
    nrrd([("type", "float"), ("dimension", "3"), ("sizes", "2 2 2"), ("encoding", "ascii"), ("spacings", "1 2 3")],
         b"0 0.5 1 1.5\n2 2.5 3 -3.5\n"))
put("nrrd", "ok_negative_dirs.nrrd",
    nrrd(base + [("encoding", "raw"), ("space dimension", "3"),
                 ("space directions", "(-1,0,0) (0,0,-2) (0,3,0)"), ("space origin", "(0,0,0)")], u8))
put("nrrd", "ok_skips.nrrd",
    nrrd(base + [("encoding", "raw"), ("line skip", "1"), ("byte skip", "2"), ("kinds", "domain domain domain"),
                 ("centers", "node node node"), ("key", "value")], b"junk line\nAB" + u8))
put("nrrd", "ok_byteskip_tail.nrrd", nrrd(base + [("encoding", "raw"), ("byte skip", "-1")], b"xyz" + u8))
put("nrrd", "ok_gzip_double_le.nrrd",
    nrrd([("type", "double"), ("dimension", "3"), ("sizes", "3 4 2"), ("endian", "little"), ("encoding", "gz")],
         gz(grid("<d", f=lambda i, j, k: i * 0.25 - k))))
put("nrrd", "bad_truncated_gzip.nrrd", nrrd(base + [("encoding", "gzip")], gz(u8)[:-12]))
put("nrrd", "bad_size_mismatch.nrrd", nrrd(base + [("encoding", "raw")], u8[:-1]))
put("nrrd", "bad_huge_dims.nrrd", nrrd([("type", "uint8"), ("dimension", "3"), ("sizes", "30000 30000 30000"),
                                         ("encoding", "raw")], b""))
put("nrrd", "bad_overflow_dims.nrrd", nrrd([("type", "double"), ("dimension", "3"),
                                             ("sizes", "9223372036854775807 9223372036854775807 2"),
                                             ("endian", "little"), ("encoding", "raw")], b""))
put("nrrd", "bad_detached.nhdr", nrrd(base + [("encoding", "raw"), ("data file", "../../etc/passwd")], b""))
put("nrrd", "bad_type.nrrd", nrrd([("type", "complex"), ("dimension", "3"), ("sizes", "3 4 2"),
                                    ("encoding", "raw")], u8))
put("nrrd", "bad_rotated.nrrd", nrrd(base + [("encoding", "raw"),
                                              ("space directions", "(1,1,0) (0,1,0) (0,0,1)")], u8))
put("nrrd", "bad_nan.nrrd", nrrd([("type", "float"), ("dimension", "3"), ("sizes", "2 2 2"), ("endian", "little"),
                                   ("encoding", "raw")], struct.pack("<8f", 0, 1, 2, float("nan"), 4, 5, 6, 7)))
put("nrrd", "bad_no_endian.nrrd", nrrd([("type", "int16"), ("dimension", "3"), ("sizes", "3 4 2"),
                                         ("encoding", "raw")], grid("<h")))

# ---- MetaImage ------------------------------------------------------------------------------------
def mha(extra, data_file, body):
    h = "ObjectType = Image\nNDims = 3\nDimSize = 3 4 2\n" + extra + "ElementDataFile = " + data_file + "\n"
    return h.encode() + body


put("mhd", "ok_local_uchar.mha", mha("ElementType = MET_UCHAR\nElementSpacing = 1 1 2\nOffset = -1 -2 -3\n",
                                      "LOCAL", u8))
put("mhd", "ok_local_zlib_short.mha",
    mha("ElementType = MET_SHORT\nBinaryData = True\nBinaryDataByteOrderMSB = True\nCompressedData = True\n",
        "LOCAL", zlib.compress(grid(">h"), 6)))
put("mhd", "ok_flip.mha", mha("ElementType = MET_FLOAT\nTransformMatrix = 1 0 0 0 -1 0 0 0 1\n", "LOCAL",
                              grid("<f")))
put("mhd", "ok_headersize.mha", mha("ElementType = MET_UCHAR\nHeaderSize = 4\n", "LOCAL", b"HEAD" + u8))
put("mhd", "bad_detached.mhd", mha("ElementType = MET_UCHAR\n", "volume.raw", b""))
put("mhd", "bad_short.mha", mha("ElementType = MET_UCHAR\n", "LOCAL", u8[:5]))
put("mhd", "bad_type.mha", mha("ElementType = MET_STRING\n", "LOCAL", u8))
put("mhd", "bad_zlib.mha", mha("ElementType = MET_UCHAR\nCompressedData = True\n", "LOCAL", b"\x78\x9c garbage"))
put("mhd", "bad_dims.mha", b"NDims = 3\nDimSize = 3 4 -2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n")

# ---- NIfTI-1 --------------------------------------------------------------------------------------
def nifti(datatype, bitpix, body, big=False, dims=(3, 4, 2), pixdim=(1, 1, 1), magic=b"n+1\0", sform=None,
          qform=None, slope=0.0, inter=0.0, vox_offset=352.0):
    e = ">" if big else "<"
    h = bytearray(352)
    struct.pack_into(e + "i", h, 0, 348)
    struct.pack_into(e + "8h", h, 40, 3, dims[0], dims[1], dims[2], 1, 1, 1, 1)
    struct.pack_into(e + "hh", h, 70, datatype, bitpix)
    struct.pack_into(e + "8f", h, 76, 1.0, pixdim[0], pixdim[1], pixdim[2], 1, 1, 1, 1)
    struct.pack_into(e + "fff", h, 108, vox_offset, slope, inter)
    if qform:
        struct.pack_into(e + "h", h, 252, 1)
        struct.pack_into(e + "6f", h, 256, *qform)
    if sform:
        struct.pack_into(e + "h", h, 254, 1)
        struct.pack_into(e + "12f", h, 280, *sform)
    h[344:348] = magic
    return bytes(h) + body


put("nifti", "ok_le_uint8.nii", nifti(2, 8, u8, pixdim=(0.5, 1, 2)))
put("nifti", "ok_be_int16.nii", nifti(4, 16, grid(">h"), big=True, slope=2.0, inter=-1.0))
put("nifti", "ok_gz_float.nii.gz", gz(nifti(16, 32, grid("<f"))))
put("nifti", "ok_sform_flip.nii", nifti(512, 16, grid("<H"), sform=(-1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 2, 0)))
put("nifti", "ok_qform.nii", nifti(256, 8, grid("<b"), qform=(0, 0, 1, 1, 2, 3)))
put("nifti", "bad_datatype.nii", nifti(128, 24, u8 * 3))
put("nifti", "bad_truncated.nii", nifti(2, 8, u8[:-3]))
put("nifti", "bad_pair.nii", nifti(2, 8, b"", magic=b"ni1\0", vox_offset=0.0)[:348])
put("nifti", "bad_truncated_gz.nii.gz", gz(nifti(2, 8, u8))[:-14])
put("nifti", "bad_huge.nii", nifti(2, 8, b"", dims=(32767, 32767, 32767)))
put("nifti", "bad_rotated.nii", nifti(2, 8, u8, sform=(1, 0.5, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0)))

# ---- Transfer functions ---------------------------------------------------------------------------
put("tf", "ok_paraview.json", """[
  {
    "Name": "seed",
    "ColorSpace": "RGB",
    "RGBPoints": [0, 0, 0, 0, 80, 0.9, 0.5, 0.3, 255, 1, 1, 1],
    "Points": [0, 0, 0.5, 0, 80, 0.1, 0.5, 0, 255, 0.8, 0.5, 0],
    "ScalarOpacityUnitDistance": 0.5
  }
]
""")
put("tf", "ok_midpoint_sharpness.json",
    '[{"RGBPoints": [-1000, 0, 0, 0, 3000, 1, 1, 1], '
    '"Points": [-1000, 0, 0.3, 0.45, 0, 1, 0.5, 1.0, 3000, 0.7, 0.5, 0]}]')
put("tf", "ok_single_object.json", '{"RGBPoints": [0, 1, 0, 0], "Points": [0, 0.5, 0.5, 0]}')
put("tf", "ok_peers.txt", "# value r g b alpha\nref 0.01\n0 0 0 0 0\n60 0.2 0.4 1.0 0.01\n255 1 1 1 0.4\n")
put("tf", "bad_no_points.json", '[{"RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}]')
put("tf", "bad_colorspace.json", '[{"ColorSpace": "Lab", "RGBPoints": [0,0,0,0], "Points": [0,1,0.5,0]}]')
put("tf", "bad_decreasing.txt", "10 0 0 0 0\n5 1 1 1 1\n")
put("tf", "bad_json.json", '[{"RGBPoints": [0, 0, 0, 0], "Points": [0, 1, 0.5')
put("tf", "bad_range.json", '[{"RGBPoints": [0, 0, 0, 1.5], "Points": [0, 1, 0.5, 0]}]')
put("tf", "bad_nested.json", "[" * 200 + "]" * 200)
