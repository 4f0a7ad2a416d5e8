// baker/cli/cmd_verify.cpp: `ibvr-bake verify ASSET.olf` — exit 0 when the asset is exactly what a
// writer wrote, 1 (one line on stderr naming the file, section and field) for any changed byte,
// truncation or trailing bytes. The checks are those of formats/SPEC.md §8.
#include "command.h"

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>

#include <cstdio>
#include <memory>
#include <string>

namespace ibvr::cli {
namespace {

int runVerify(const std::string& path) {
    formats::AssetReader reader;
    if (formats::Status s = reader.openFile(path); !s.ok()) return fail(s);
    if (formats::Status s = reader.verify(); !s.ok()) return fail(s);
    std::printf("%s: OK (.olf %u.%u, %zu sections, %llu bytes, %u key views%s)\n", path.c_str(), reader.majorVersion(),
                reader.minorVersion(), reader.sections().size(), static_cast<unsigned long long>(reader.fileSize()),
                reader.keyViewCount(), reader.hasRaySlices() ? ", ray slices" : "");
    return 0;
}

IBVR_BAKE_COMMAND("verify", "check every byte of an asset (exit 0 intact, 1 otherwise)", 71,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto path = std::make_shared<std::string>();
                      sub.add_option("ASSET", *path, "The .olf asset")->required();
                      return [path] { return runVerify(*path); };
                  });

}  // namespace
}  // namespace ibvr::cli
