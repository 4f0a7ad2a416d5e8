// tests/cli/cli_test_util.h: what the command-line tests share: a small blob volume with a peers'
// text TF on disk, running a command (or ibvr-bake, keeping its stderr), and PSNR between two PNGs.
#pragma once

#include "test_util.h"

#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/rayslices.h>

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace ibvr::test {

// A 32^3 uint8 blob, box [-1, 1]^3, as NRRD, and a peers' text TF, in a fresh temporary directory.
struct Inputs {
    std::string dir, volume, tf;
};

inline Inputs makeInputs(const std::string& tag) {
    Inputs in;
    in.dir = makeTempDir(tag);
    in.volume = in.dir + "/blob.nrrd";
    in.tf = in.dir + "/tf.txt";
    const int n = 32;
    baker::VolumeInfo info;
    info.dims = {n, n, n};
    info.spacing = {2.0 / (n - 1), 2.0 / (n - 1), 2.0 / (n - 1)};
    info.origin = {-1, -1, -1};
    info.source_type = baker::ScalarType::UInt8;
    std::vector<float> v(size_t(n) * n * n);
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const double px = -1 + 2.0 * x / (n - 1), py = -1 + 2.0 * y / (n - 1), pz = -1 + 2.0 * z / (n - 1);
                const double r = std::sqrt(px * px + py * py + pz * pz);
                v[(size_t(z) * n + y) * n + x] = float(std::round(255.0 * std::exp(-3.0 * r * r)));
            }
    info.value_min = 0;
    info.value_max = 255;
    baker::MemoryVolume vol(info, std::move(v));
    EXPECT_TRUE(baker::writeNrrd(in.volume, vol).ok());
    std::ofstream(in.tf) << "ref 0.05\n0 0 0 0 0\n40 0.2 0.4 1 0\n120 0.2 1 0.3 0.1\n255 1 1 1 0.5\n";
    return in;
}

// Exit status of a shell command (stdout dropped, stderr to err_file); -1 when it did not exit.
// True when ibvr-bake was built with MPI and mpirun is installed (the mpirun tests skip otherwise).
inline bool haveMpi() {
#ifdef IBVR_TEST_BAKE_HAS_MPI
    return std::system("command -v mpirun >/dev/null 2>&1") == 0;
#else
    return false;
#endif
}

inline int run(const std::string& cmd, const std::string& err_file = "/dev/null") {
    int rc = std::system((cmd + " >/dev/null 2>" + err_file).c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// How an ibvr-bake run ended: its exit status (-1 when it did not exit) and its stderr.
struct BakeResult {
    int code = -1;
    std::string err;
};

// Runs `ibvr-bake ARGS` (stdout left as it is, stderr kept in DIR/stderr.txt), for tests that check
// an error message as well as the status.
inline BakeResult bake(const std::string& args, const std::string& dir) {
    const std::string err_file = dir + "/stderr.txt";
    const std::string cmd = toolPath("ibvr-bake") + " " + args + " 2>" + err_file;
    const int status = std::system(cmd.c_str());
    BakeResult r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = readFileBytes(err_file);
    return r;
}

// PSNR of the RGB channels of two PNGs (peak 255); 0 when they cannot be compared.
inline double psnrRgb(const std::string& a, const std::string& b) {
    ibvr::formats::ImageRGBA x, y;
    EXPECT_TRUE(ibvr::formats::readPngRGBA(a, &x).ok()) << a;
    EXPECT_TRUE(ibvr::formats::readPngRGBA(b, &y).ok()) << b;
    if (x.width != y.width || x.height != y.height || x.rgba.empty()) return 0;
    double se = 0;
    for (size_t i = 0; i < x.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c) se += std::pow(double(x.rgba[i + c]) - double(y.rgba[i + c]), 2);
    double mse = se / double(x.width * x.height * 3);
    return mse == 0 ? 1e9 : 10 * std::log10(1.0 / mse);
}

}  // namespace ibvr::test
