// formats/golden/make_golden.cpp: writes the golden asset (golden_asset.h) and the zstd version it
// was made with. Run through formats/golden/regenerate.sh.
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/testing/golden_asset.h>

#include <zstd.h>

#include <cstdio>
#include <fstream>
#include <string>

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
        return 1;
    }
    const std::string dir = argv[1];
    ibvr::formats::Status s = ibvr::formats::writeAsset(dir + "/tiny.olf", ibvr::formats::golden::tinyAsset());
    if (!s.ok()) {
        std::fprintf(stderr, "make_golden: %s\n", s.message.c_str());
        return 1;
    }
    // Compressed bytes are only reproducible with the same zstd version; the golden-bytes test
    // compares writer output to tiny.olf only when the versions match.
    std::ofstream(dir + "/tiny.olf.zstd-version") << ZSTD_versionNumber() << "\n";
    std::printf("wrote %s/tiny.olf (zstd %s)\n", dir.c_str(), ZSTD_versionString());
    return 0;
}
