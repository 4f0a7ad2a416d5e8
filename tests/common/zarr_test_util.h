// tests/common/zarr_test_util.h: the OME-Zarr test images, written once per test process by the
// reference writer (tests/volumes/write_zarr.py, Debian's /usr/bin/python3 with python3-zarr) from
// the shared NRRDs. Tests skip when IBVR_DATA is unset and fail when it is set but a volume or the
// writer is broken.
#pragma once

#include "test_util.h"

#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>

namespace ibvr::test {

inline const char* kZarrCt = "ct_head_headsq_64x64x93_int16";
inline const char* kZarrMri = "mri_head_headmrvolume_48x62x42_uint8";

struct ZarrImages {
    bool have_data = false;  // IBVR_DATA is set
    std::string error;       // why the images could not be written ("" = fine)
    std::string dir;         // DIR/STEM_VARIANT.zarr
    std::string nrrd(const char* stem) const { return dataVolume(std::string(stem) + ".nrrd"); }
    std::string zarr(const char* stem, const std::string& variant) const {
        return dir + "/" + stem + "_" + variant + ".zarr";
    }
};

inline const ZarrImages& zarrImages() {
    static const ZarrImages images = [] {
        ZarrImages z;
        z.have_data = std::getenv("IBVR_DATA") != nullptr;
        if (!z.have_data) return z;
        const std::string ct = dataVolume(std::string(kZarrCt) + ".nrrd");
        const std::string mri = dataVolume(std::string(kZarrMri) + ".nrrd");
        if (ct.empty() || mri.empty()) {
            z.error = "IBVR_DATA is set but " + std::string(kZarrCt) + ".nrrd or " + kZarrMri + ".nrrd is missing";
            return z;
        }
        // ctest runs every test in its own process: the images are written once into the build tree,
        // keyed by the script's text, and moved into place whole (rename) so parallel tests never
        // see half of them.
        const std::string script = std::string(IBVR_SOURCE_DIR) + "/tests/volumes/write_zarr.py";
        const size_t key = std::hash<std::string>()(readFileBytes(script) + ct + mri);
        z.dir = std::string(IBVR_BINARY_DIR) + "/Testing/zarr_images_" + std::to_string(key);
        if (std::filesystem::is_directory(z.dir)) return z;
        const std::string tmp = z.dir + ".tmp" + std::to_string(::getpid());
        std::filesystem::create_directories(tmp);
        const std::string log = tmp + ".log";
        const std::string cmd =
            "/usr/bin/python3 " + script + " --out " + tmp + " " + ct + " " + mri + " >" + log + " 2>&1";
        if (std::system(cmd.c_str()) != 0) {
            z.error = "write_zarr.py failed: " + readFileBytes(log);
        } else if (std::rename(tmp.c_str(), z.dir.c_str()) != 0 && !std::filesystem::is_directory(z.dir)) {
            z.error = "cannot move the images to " + z.dir;
        }
        std::error_code ec;
        std::filesystem::remove_all(tmp, ec);
        std::filesystem::remove(log, ec);
        return z;
    }();
    return images;
}

}  // namespace ibvr::test

// Skips without IBVR_DATA, fails when the images could not be made.
#define IBVR_REQUIRE_ZARR_IMAGES(var)                                 \
    const ::ibvr::test::ZarrImages& var = ::ibvr::test::zarrImages(); \
    if (!var.have_data) GTEST_SKIP() << "IBVR_DATA not set";          \
    ASSERT_TRUE(var.error.empty()) << var.error
