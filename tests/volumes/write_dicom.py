#!/usr/bin/python3
# tests/volumes/write_dicom.py NRRD OUTDIR: writes, with pydicom (and GDCM's gdcmconv for the compressed
# copies), the DICOM inputs the reader's tests read (tests/baker/test_volume_dicom.cpp,
# tests/cli/test_cli_dicom.cpp), all from one shared int16 NRRD volume (the CT head), so a test can
# show that the same voxels come back through every form:
#   ct/          axial series, one file per slice, file names shuffled, InstanceNumbers scrambled,
#                stored = HU + 1024 with RescaleIntercept -1024, plus a README and a non-image DICOM
#                file (both must be skipped);
#   ct.nrrd      the same volume as raw NRRD with the series' origin (space origin = IPP of slice 0);
#   coronal/     the same voxels as a coronal series, rows running down patient z (a flip), slices
#                along patient y, PixelSpacing 1.5\3.2 (row \ column spacing differ), 12 bits stored
#                in 16 signed (stored = HU - 2048, high 4 bits left zero: needs sign extension);
#   rle/, jpegls/  ct/ converted by `gdcmconv --rle` / `gdcmconv --jpegls` (both lossless);
#   multiframe.dcm the volume as one Enhanced CT file, frames in shuffled order, per-frame positions;
#   bad_*/       small series the reader must refuse (two series, a missing slice, unequal sizes,
#                oblique, duplicate positions, an undecodable transfer syntax, a truncated file, RGB).
# Run by the tests with Debian's /usr/bin/python3 (pydicom 2.3, numpy).
import gzip
import os
import random
import shutil
import subprocess
import sys

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.sequence import Sequence
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

CT_IMAGE = "1.2.840.10008.5.1.4.1.1.2"
ENHANCED_CT = "1.2.840.10008.5.1.4.1.1.2.1"
ORIGIN = (-100.8, -100.8, -69.0)  # patient LPS mm of voxel (0,0,0); DS strings as written


def read_nrrd(path):
    raw = open(path, "rb").read()
    end = raw.index(b"\n\n")
    fields = {}
    for line in raw[:end].decode().splitlines()[1:]:
        if line.startswith("#") or ":" not in line:
            continue
        k, v = line.split(":", 1)
        fields[k.strip()] = v.strip()
    assert fields["type"] in ("int16", "short"), fields["type"]
    sizes = [int(x) for x in fields["sizes"].split()]
    spacing = [float(x) for x in fields["spacings"].split()]
    data = raw[end + 2:]
    if fields.get("encoding") == "gzip":
        data = gzip.decompress(data)
    vol = np.frombuffer(data, dtype="<i2").reshape(sizes[2], sizes[1], sizes[0])  # [z][y][x]
    return vol, spacing


def ds_text(v):
    return repr(float(v)) if len(repr(float(v))) <= 16 else "%.10g" % v


def base_dataset(series_uid, study_uid, description, sop_class=CT_IMAGE):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop_class
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.is_little_endian = True
    ds.is_implicit_VR = False
    ds.SOPClassUID = sop_class
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = study_uid
    ds.SeriesInstanceUID = series_uid
    ds.SeriesDescription = description
    ds.Modality = "CT"
    ds.PatientName = "ibvr^test"
    ds.PatientID = "ibvr"
    return ds


def set_pixels(ds, plane, bits_stored=16, signed=True):
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.Rows, ds.Columns = plane.shape
    ds.BitsAllocated = 16
    ds.BitsStored = bits_stored
    ds.HighBit = bits_stored - 1
    ds.PixelRepresentation = 1 if signed else 0
    ds.PixelData = np.ascontiguousarray(plane).astype("<i2" if signed else "<u2").tobytes()


def write_series(out_dir, slices, geometry, rescale, description, names_seed, bits_stored=16, series_uid=None,
                 study_uid=None, extra=None):
    """slices: list of 2-D arrays [row][column] (stored values), geometry(k) -> (ipp, iop, pixel_spacing)."""
    os.makedirs(out_dir, exist_ok=True)
    series_uid = series_uid or generate_uid()
    study_uid = study_uid or generate_uid()
    rng = random.Random(names_seed)
    names = ["IM%05d" % i for i in rng.sample(range(10000, 99999), len(slices))]
    numbers = rng.sample(range(1, 10 * len(slices)), len(slices))
    paths = []
    for k, plane in enumerate(slices):
        ds = base_dataset(series_uid, study_uid, description)
        ipp, iop, ps = geometry(k)
        ds.InstanceNumber = numbers[k]
        ds.ImagePositionPatient = [ds_text(v) for v in ipp]
        ds.ImageOrientationPatient = [ds_text(v) for v in iop]
        ds.PixelSpacing = [ds_text(v) for v in ps]
        ds.SliceThickness = "99"  # wrong on purpose: spacing must come from the positions
        ds.RescaleSlope = "1"
        ds.RescaleIntercept = ds_text(rescale)
        ds.RescaleType = "HU"
        set_pixels(ds, plane, bits_stored=bits_stored)
        if extra:
            extra(k, ds)
        path = os.path.join(out_dir, names[k])
        ds.save_as(path, write_like_original=False)
        paths.append(path)
    return paths


def write_nrrd_lps(path, vol, spacing, origin):
    nz, ny, nx = vol.shape
    header = (
        "NRRD0004\n# the CT head with the DICOM series' origin (tests/volumes/write_dicom.py)\n"
        "type: int16\ndimension: 3\nspace: left-posterior-superior\nsizes: %d %d %d\n"
        "space directions: (%s,0,0) (0,%s,0) (0,0,%s)\nspace origin: (%s,%s,%s)\nendian: little\nencoding: raw\n\n"
        % (nx, ny, nz, ds_text(spacing[0]), ds_text(spacing[1]), ds_text(spacing[2]), ds_text(origin[0]),
           ds_text(origin[1]), ds_text(origin[2])))
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(np.ascontiguousarray(vol).astype("<i2").tobytes())


def axial(vol, spacing, origin):
    sx, sy, sz = spacing
    return [vol[k] for k in range(vol.shape[0])], lambda k: (
        (origin[0], origin[1], origin[2] + k * sz), (1, 0, 0, 0, 1, 0), (sy, sx))


def write_multiframe(path, vol, spacing, origin, intercept, seed):
    nz, ny, nx = vol.shape
    rng = random.Random(seed)
    order = list(range(nz))
    rng.shuffle(order)  # file frame f holds slice order[f]
    ds = base_dataset(generate_uid(), generate_uid(), "ct head multi-frame", sop_class=ENHANCED_CT)
    ds.NumberOfFrames = nz
    shared = Dataset()
    pm = Dataset()
    pm.PixelSpacing = [ds_text(spacing[1]), ds_text(spacing[0])]
    pm.SliceThickness = "99"
    shared.PixelMeasuresSequence = Sequence([pm])
    po = Dataset()
    po.ImageOrientationPatient = ["1", "0", "0", "0", "1", "0"]
    shared.PlaneOrientationSequence = Sequence([po])
    pv = Dataset()
    pv.RescaleSlope = "1"
    pv.RescaleIntercept = ds_text(intercept)
    pv.RescaleType = "HU"
    shared.PixelValueTransformationSequence = Sequence([pv])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])
    frames = []
    for f in range(nz):
        item = Dataset()
        pp = Dataset()
        pp.ImagePositionPatient = [ds_text(origin[0]), ds_text(origin[1]), ds_text(origin[2] + order[f] * spacing[2])]
        item.PlanePositionSequence = Sequence([pp])
        frames.append(item)
    ds.PerFrameFunctionalGroupsSequence = Sequence(frames)
    set_pixels(ds, np.zeros((ny, nx), dtype=np.int16))
    stack = np.stack([vol[order[f]] for f in range(nz)]).astype(np.int32) - intercept
    ds.PixelData = stack.astype("<i2").tobytes()
    ds.save_as(path, write_like_original=False)


def main():
    nrrd, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    vol, spacing = read_nrrd(nrrd)  # HU
    nz, ny, nx = vol.shape
    sx, sy, sz = spacing

    write_nrrd_lps(os.path.join(out, "ct.nrrd"), vol, spacing, ORIGIN)

    # Axial: stored = HU + 1024, intercept -1024.
    stored = (vol.astype(np.int32) + 1024).astype(np.int16)
    planes, geom = axial(stored, spacing, ORIGIN)
    ct_files = write_series(os.path.join(out, "ct"), planes, geom, -1024, "ct head axial", 1)
    with open(os.path.join(out, "ct", "README"), "w") as f:
        f.write("not DICOM: the reader skips this file\n")
    report = base_dataset(generate_uid(), generate_uid(), "a non-image object", sop_class="1.2.840.10008.5.1.4.1.1.88.11")
    report.save_as(os.path.join(out, "ct", "ZZREPORT"), write_like_original=False)

    # Coronal, rows down patient z (coldir = -z), slices along +y: row r of slice j holds HU[z = nz-1-r][y = j].
    cor_stored = vol.astype(np.int32) - 2048  # 12-bit signed range
    assert cor_stored.min() >= -2048 and cor_stored.max() <= 2047
    planes = [np.ascontiguousarray(cor_stored[::-1, j, :]) for j in range(ny)]
    planes = [(p & 0x0FFF).astype(np.uint16).view(np.int16) for p in planes]  # bits above HighBit zero
    top = ORIGIN[2] + (nz - 1) * sz
    write_series(os.path.join(out, "coronal"), planes,
                 lambda j: ((ORIGIN[0], ORIGIN[1] + j * sy, top), (1, 0, 0, 0, 0, -1), (sz, sx)), 2048,
                 "ct head coronal", 2, bits_stored=12)

    for mode in ("rle", "jpegls"):
        d = os.path.join(out, mode)
        os.makedirs(d, exist_ok=True)
        for p in ct_files:
            subprocess.run(["gdcmconv", "--" + mode, p, os.path.join(d, os.path.basename(p))], check=True)

    write_multiframe(os.path.join(out, "multiframe.dcm"), vol, spacing, ORIGIN, -1024, 3)

    # Small series to refuse: 6 slices of 8x8.
    small = [np.full((8, 8), 100 + k, dtype=np.int16) for k in range(6)]

    def sgeom(k, iop=(1, 0, 0, 0, 1, 0)):
        return ((0, 0, 2.0 * k), iop, (1, 1))

    uid = generate_uid()
    study = generate_uid()
    write_series(os.path.join(out, "bad_two_series"), small, sgeom, 0, "first", 4, series_uid=uid, study_uid=study)
    write_series(os.path.join(out, "bad_two_series"), small[:2], sgeom, 0, "second", 5, study_uid=study)
    paths = write_series(os.path.join(out, "bad_missing"), small, sgeom, 0, "gap", 6)
    by_pos = sorted(paths, key=lambda p: float(pydicom.dcmread(p).ImagePositionPatient[2]))
    os.remove(by_pos[3])
    mixed = list(small)
    mixed[2] = np.zeros((8, 6), dtype=np.int16)
    write_series(os.path.join(out, "bad_unequal"), mixed, sgeom, 0, "unequal", 7)
    c, s = np.cos(0.3), np.sin(0.3)
    write_series(os.path.join(out, "bad_oblique"), small,
                 lambda k: ((0, 0, 2.0 * k), (c, s, 0, -s, c, 0), (1, 1)), 0, "oblique", 8)
    write_series(os.path.join(out, "bad_duplicate"), small, lambda k: sgeom(min(k, 4)), 0, "duplicate", 9)

    paths = write_series(os.path.join(out, "bad_transfer_syntax"), small, sgeom, 0, "mpeg2", 10)
    ds = pydicom.dcmread(paths[2])
    ds.file_meta.TransferSyntaxUID = "1.2.840.10008.1.2.4.100"  # MPEG2 video: GDCM has no decoder
    ds.PixelData = pydicom.encaps.encapsulate([b"\x00\x00\x01\xb3" + b"\x00" * 60])
    ds["PixelData"].VR = "OB"
    ds["PixelData"].is_undefined_length = True
    ds.is_implicit_VR = False
    ds.save_as(paths[2], write_like_original=False)

    paths = write_series(os.path.join(out, "bad_truncated"), small, sgeom, 0, "truncated", 11)
    size = os.path.getsize(paths[3])
    with open(paths[3], "r+b") as f:
        f.truncate(size - 40)

    def rgb(k, ds):
        ds.SamplesPerPixel = 3
        ds.PhotometricInterpretation = "RGB"
        ds.PlanarConfiguration = 0
        ds.BitsAllocated = 8
        ds.BitsStored = 8
        ds.HighBit = 7
        ds.PixelRepresentation = 0
        ds.PixelData = bytes(8 * 8 * 3)

    write_series(os.path.join(out, "bad_rgb"), small, sgeom, 0, "rgb", 12, extra=rgb)


if __name__ == "__main__":
    main()
