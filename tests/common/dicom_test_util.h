// tests/common/dicom_test_util.h: the DICOM inputs the DICOM tests read, written once per test program
// by tests/volumes/write_dicom.py (pydicom, gdcmconv) from the shared CT head NRRD.
#pragma once

#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <functional>
#include <string>

namespace ibvr::test {

inline const char* kDicomSourceVolume = "ct_head_headsq_64x64x93_int16.nrrd";

// The directory write_dicom.py filled (see its header for what is in it); "" with *skip set when
// IBVR_DATA is unset, "" with *error set when the script failed. The files are written once per
// build tree and script version (test programs run in parallel share them under a lock).
inline std::string dicomInputs(bool* skip, std::string* error) {
    static std::string dir, err;
    static bool done = false, skipped = false;
    if (!done) {
        done = true;
        const char* data = std::getenv("IBVR_DATA");
        if (!data || !*data) {
            skipped = true;
        } else {
            const std::string nrrd = std::string(data) + "/volumes/" + kDicomSourceVolume;
            const std::string script = std::string(IBVR_TEST_SOURCE_DIR) + "/volumes/write_dicom.py";
            const std::string base = std::string(IBVR_BINARY_DIR) + "/Testing";
            const std::string out =
                base + "/dicom_inputs_" + std::to_string(std::hash<std::string>()(readFileBytes(script) + nrrd));
            const std::string cmd = "mkdir -p " + base + " && flock " + base + "/dicom_inputs.lock sh -c 'test -f " +
                                    out + "/done || { rm -rf " + out + " && mkdir -p " + out + " && /usr/bin/python3 " +
                                    script + " " + nrrd + " " + out + " >" + out + ".log 2>&1 && touch " + out +
                                    "/done; }'";
            const int rc = std::system(cmd.c_str());
            if (!WIFEXITED(rc) || WEXITSTATUS(rc) != 0)
                err = "write_dicom.py failed (" + cmd + "): " + readFileBytes(out + ".log");
            else
                dir = out;
        }
    }
    *skip = skipped;
    *error = err;
    return dir;
}

}  // namespace ibvr::test

// Skips the test without IBVR_DATA, fails it when the inputs could not be written.
#define IBVR_REQUIRE_DICOM(var)                                                   \
    bool var##_skip = false;                                                      \
    std::string var##_error;                                                      \
    const std::string var = ::ibvr::test::dicomInputs(&var##_skip, &var##_error); \
    if (var##_skip) GTEST_SKIP() << "IBVR_DATA not set";                          \
    ASSERT_TRUE(var##_error.empty()) << var##_error
