#!/usr/bin/python3
"""tests/corpus/zarr/make_seeds.py: writes the seed corpus of fuzz/fuzz_zarr.cpp (also replayed by
tests/baker/test_volume_zarr.cpp, ZarrCorpus). Each seed is .zattrs text, a NUL byte, .zarray text, a
NUL byte, and the stored bytes of chunk 0.0.0 (parseZarrFromMemory, baker/src/volume/zarr_read.h),
encoded with numcodecs (Debian python3-numcodecs). ok_* must parse, bad_* must be refused.

    /usr/bin/python3 tests/corpus/zarr/make_seeds.py
"""
import json
import os

import numcodecs
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SPACE = [{"name": "z", "type": "space"}, {"name": "y", "type": "space"}, {"name": "x", "type": "space", "unit": "um"}]


def attrs(axes=SPACE, scale=None, translation=None, extra=None):
    n = len(axes)
    t = [{"type": "scale", "scale": scale or [1.0] * n}]
    if translation:
        t.append({"type": "translation", "translation": translation})
    ms = {"version": "0.4", "axes": axes, "datasets": [{"path": "0", "coordinateTransformations": t}]}
    ms.update(extra or {})
    return {"multiscales": [ms]}


def zarray(shape, chunks, dtype, compressor, fill=0, **kw):
    d = {"zarr_format": 2, "shape": shape, "chunks": chunks, "dtype": dtype, "compressor": compressor,
         "fill_value": fill, "order": "C", "filters": None}
    d.update(kw)
    return d


def seed(name, a, z, chunk):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(json.dumps(a).encode() + b"\0" + json.dumps(z).encode() + b"\0" + chunk)


def main():
    rng = np.random.default_rng(21)
    u1 = rng.integers(0, 255, size=(4, 4, 4), dtype=np.uint8)
    i2 = rng.integers(-1000, 3000, size=(3, 4, 5)).astype("<i2")
    f4 = rng.random(size=(2, 3, 4)).astype(">f4")
    blosc_lz4 = numcodecs.Blosc(cname="lz4", shuffle=numcodecs.Blosc.SHUFFLE)
    blosc_zstd = numcodecs.Blosc(cname="zstd", shuffle=numcodecs.Blosc.BITSHUFFLE)

    seed("ok_zlib_u1", attrs(translation=[1.0, 2.0, 3.0]), zarray([5, 6, 7], [4, 4, 4], "|u1", {"id": "zlib", "level": 1}),
         numcodecs.Zlib(1).encode(u1.tobytes()))
    seed("ok_gzip_u1", attrs(), zarray([4, 4, 4], [4, 4, 4], "|u1", {"id": "gzip", "level": 1}),
         numcodecs.GZip(1).encode(u1.tobytes()))
    seed("ok_blosc_lz4_i2", attrs(scale=[1.5, 0.5, 0.5]),
         zarray([3, 8, 9], [3, 4, 5], "<i2", blosc_lz4.get_config(), fill=-1000), blosc_lz4.encode(i2.tobytes()))
    seed("ok_blosc_zstd_i2", attrs(), zarray([3, 4, 5], [3, 4, 5], "<i2", blosc_zstd.get_config()),
         blosc_zstd.encode(i2.tobytes()))
    seed("ok_zstd_f4_be", attrs(), zarray([2, 3, 4], [2, 3, 4], ">f4", {"id": "zstd", "level": 1}, fill="NaN"),
         numcodecs.Zstd(1).encode(f4.tobytes()))
    tc = [{"name": "t", "type": "time"}, {"name": "c", "type": "channel"}] + SPACE
    seed("ok_raw_tczyx", attrs(axes=tc, extra={"coordinateTransformations": [{"type": "scale", "scale": [1, 1, 2, 2, 2]}]}),
         zarray([1, 1, 4, 4, 4], [1, 1, 4, 4, 4], "|u1", None, dimension_separator="/"), u1.tobytes())

    seed("bad_axes_order", attrs(axes=[SPACE[1], SPACE[0], SPACE[2]]),
         zarray([4, 4, 4], [4, 4, 4], "|u1", None), u1.tobytes())
    seed("bad_t_size_2", attrs(axes=[{"name": "t", "type": "time"}] + SPACE),
         zarray([2, 4, 4, 4], [1, 4, 4, 4], "|u1", None), u1.tobytes())
    seed("bad_size_lie_raw", attrs(), zarray([4, 4, 4], [4, 4, 4], "|u1", None), u1.tobytes()[:-1])
    seed("bad_size_lie_zlib", attrs(), zarray([4, 4, 5], [4, 4, 5], "|u1", {"id": "zlib"}),
         numcodecs.Zlib(1).encode(u1.tobytes()))
    seed("bad_size_lie_zstd", attrs(), zarray([4, 4, 8], [4, 4, 8], "|u1", {"id": "zstd"}),
         numcodecs.Zstd(1).encode(u1.tobytes()))
    good = bytearray(blosc_lz4.encode(i2.tobytes()))
    seed("bad_blosc_truncated", attrs(), zarray([3, 4, 5], [3, 4, 5], "<i2", blosc_lz4.get_config()), bytes(good[:20]))
    good[4] ^= 0x10
    seed("bad_blosc_nbytes", attrs(), zarray([3, 4, 5], [3, 4, 5], "<i2", blosc_lz4.get_config()), bytes(good))
    seed("bad_huge_shape", attrs(), zarray([1 << 20, 1 << 20, 1 << 20], [4, 4, 4], "|u1", None), u1.tobytes())
    seed("bad_huge_chunk", attrs(), zarray([4, 4, 4], [1 << 20, 1 << 20, 1 << 20], "|u1", None), u1.tobytes())
    seed("bad_dtype_i8", attrs(), zarray([4, 4, 4], [4, 4, 4], "<i8", None), u1.tobytes())
    seed("bad_order_f", attrs(), zarray([4, 4, 4], [4, 4, 4], "|u1", None, order="F"), u1.tobytes())
    seed("bad_filter", attrs(), zarray([4, 4, 4], [4, 4, 4], "|u1", None, filters=[{"id": "delta", "dtype": "|u1"}]),
         u1.tobytes())
    seed("bad_codec_lz4", attrs(), zarray([4, 4, 4], [4, 4, 4], "|u1", {"id": "lz4"}), u1.tobytes())
    bad_path = attrs()
    bad_path["multiscales"][0]["datasets"][0]["path"] = "../0"
    seed("bad_dataset_path", bad_path, zarray([4, 4, 4], [4, 4, 4], "|u1", None), u1.tobytes())
    seed("bad_scale_zero", attrs(scale=[1, 0, 1]), zarray([4, 4, 4], [4, 4, 4], "|u1", None), u1.tobytes())
    with open(os.path.join(HERE, "bad_json"), "wb") as f:
        f.write(b'{"multiscales": [\0{}\0')
    with open(os.path.join(HERE, "bad_no_separator"), "wb") as f:
        f.write(json.dumps(attrs()).encode())


if __name__ == "__main__":
    main()
