#!/usr/bin/python3
# tests/corpus/dicom/make_seeds.py: regenerates the seed corpus of fuzz/fuzz_dicom.cpp (small one-file
# DICOM inputs, read from memory) with pydicom and gdcmconv. ok_* must read, bad_* must be refused
# naming the seed (tests/baker/test_corpus_dicom.cpp). Run from anywhere: /usr/bin/python3 make_seeds.py
import os
import subprocess
import sys

import numpy as np
import pydicom

here = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(here, "..", "..", "volumes"))
import write_dicom as w  # noqa: E402


def multiframe(name, vol, spacing=(0.5, 0.25, 2.0), intercept=-1024, seed=1, edit=None):
    path = os.path.join(here, name)
    w.write_multiframe(path, vol, spacing, (1.0, 2.0, 3.0), intercept, seed)
    if edit:
        ds = pydicom.dcmread(path)
        edit(ds)
        ds.save_as(path, write_like_original=False)
    return path


def main():
    rng = np.random.default_rng(7)
    vol = rng.integers(-1000, 2000, size=(3, 4, 5)).astype(np.int16)  # 5 columns, 4 rows, 3 frames
    multiframe("ok_multiframe_int16.dcm", vol)
    p = multiframe("ok_multiframe_rle.dcm", vol, seed=2)
    subprocess.run(["gdcmconv", "--rle", p, p], check=True)
    p = multiframe("ok_multiframe_jpegls.dcm", vol, seed=3)
    subprocess.run(["gdcmconv", "--jpegls", p, p], check=True)

    def one_frame(ds):
        seq = ds.PerFrameFunctionalGroupsSequence
        ds.PerFrameFunctionalGroupsSequence = pydicom.sequence.Sequence([seq[0]])
        ds.NumberOfFrames = 1
        ds.PixelData = ds.PixelData[: 4 * 5 * 2]

    multiframe("bad_single_frame.dcm", vol, edit=one_frame)

    def oblique(ds):
        ds.SharedFunctionalGroupsSequence[0].PlaneOrientationSequence[0].ImageOrientationPatient = [
            "0.8", "0.6", "0", "-0.6", "0.8", "0"]

    multiframe("bad_oblique.dcm", vol, edit=oblique)

    def gap(ds):
        ds.PerFrameFunctionalGroupsSequence[0].PlanePositionSequence[0].ImagePositionPatient = ["1", "2", "-20"]

    multiframe("bad_gap.dcm", vol, edit=gap)

    def no_positions(ds):
        del ds.PerFrameFunctionalGroupsSequence[1].PlanePositionSequence

    multiframe("bad_no_position.dcm", vol, edit=no_positions)

    def frames_mismatch(ds):
        ds.NumberOfFrames = 4

    multiframe("bad_frame_count.dcm", vol, edit=frames_mismatch)
    p = multiframe("bad_truncated.dcm", vol)
    data = open(p, "rb").read()
    open(p, "wb").write(data[:-7])


if __name__ == "__main__":
    main()
