// baker/cli/cmd_inspect.cpp: `ibvr-bake inspect [--json] ASSET.olf` — what an asset holds: format
// version, metadata, key-view cameras, proxy and BSP sizes, and the section table. Opens the asset
// with the same checks as the runtime (header, table, small sections); `verify` checks every byte.
#include "command.h"

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/rayslices.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

namespace ibvr::cli {
namespace {

struct TooDeep {};

// The metadata is untrusted text: parse it with a nesting cap (dump() recurses).
bool parseMetadata(std::string_view text, nlohmann::json* out) {
    try {
        *out = nlohmann::json::parse(text.begin(), text.end(),
                                     [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
                                         if (depth > 64) throw TooDeep{};
                                         return true;
                                     });
        return true;
    } catch (const TooDeep&) {
    } catch (const nlohmann::json::exception&) {
    }
    return false;
}

std::string humanBytes(uint64_t n) {
    char buf[32];
    if (n < 10 * 1024)
        std::snprintf(buf, sizeof buf, "%llu B", static_cast<unsigned long long>(n));
    else if (n < 10ull * 1024 * 1024)
        std::snprintf(buf, sizeof buf, "%.1f KiB", double(n) / 1024);
    else
        std::snprintf(buf, sizeof buf, "%.1f MiB", double(n) / (1024.0 * 1024));
    return buf;
}

int runInspect(const std::string& path, bool json) {
    formats::AssetReader reader;
    if (formats::Status s = reader.openFile(path); !s.ok()) return fail(s);
    const auto sections = reader.sections();
    const auto& cams = reader.cameras();
    nlohmann::json meta;
    const bool meta_ok = parseMetadata(reader.metadataJson(), &meta);
    if (json) {
        nlohmann::json doc;
        doc["file"] = path;
        doc["format_version"] = std::to_string(reader.majorVersion()) + "." + std::to_string(reader.minorVersion());
        doc["file_size"] = reader.fileSize();
        if (meta_ok) {
            doc["metadata"] = meta;
        } else {
            doc["metadata"] = nullptr;
            doc["metadata_text"] = std::string(reader.metadataJson());
        }
        // The same camera objects as views.json (formats/RAYSLICES.md §3).
        doc["cameras"] = nlohmann::json::parse(formats::camerasToJson(cams))["views"];
        doc["proxy"] = {{"vertices", reader.proxy().vertexCount()}, {"triangles", reader.proxy().triangleCount()}};
        doc["bsp_nodes"] = reader.bsp().size();
        doc["key_views"] = reader.keyViewCount();
        doc["ray_slices"] = reader.hasRaySlices();
        nlohmann::json list = nlohmann::json::array();
        for (const auto& s : sections)
            list.push_back({{"name", s.name},
                            {"type", std::string(reinterpret_cast<const char*>(&s.type), 4)},
                            {"critical", s.critical},
                            {"offset", s.offset},
                            {"stored_size", s.stored_size},
                            {"decoded_size", s.decoded_size}});
        doc["sections"] = std::move(list);
        // Invalid UTF-8 in the untrusted metadata is replaced rather than aborting the dump.
        std::printf("%s\n", doc.dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
        return 0;
    }
    std::printf("%s: .olf %u.%u, %s, %zu sections\n", path.c_str(), reader.majorVersion(), reader.minorVersion(),
                humanBytes(reader.fileSize()).c_str(), sections.size());
    if (meta_ok && meta.is_object()) {
        for (const auto& [key, value] : meta.items()) {
            std::string v = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
            if (v.size() > 100) v = v.substr(0, 97) + "...";
            std::printf("  %-18s %s\n", key.c_str(), v.c_str());
        }
    } else {
        std::printf("  metadata           (not a JSON object, %zu bytes)\n", reader.metadataJson().size());
    }
    std::printf("  key views          %u", reader.keyViewCount());
    if (!cams.empty()) {
        const auto& c = cams.front();
        if (c.isOrtho())
            std::printf(" (first: %ux%u, orthographic, height %g)", c.width, c.height, c.ortho_height);
        else
            std::printf(" (first: %ux%u, fov %g deg)", c.width, c.height, c.fov_deg);
    }
    std::printf("\n  proxy              %u vertices, %u triangles, %zu BSP nodes\n", reader.proxy().vertexCount(),
                reader.proxy().triangleCount(), reader.bsp().size());
    std::printf("  ray slices         %s\n", reader.hasRaySlices() ? "yes" : "no");
    uint64_t stored = 0, decoded = 0;
    for (const auto& s : sections) stored += s.stored_size, decoded += s.decoded_size;
    std::printf("  payload            %s stored, %s decoded\n", humanBytes(stored).c_str(),
                humanBytes(decoded).c_str());
    std::printf("  %-16s %-4s %12s %12s %12s\n", "section", "crit", "offset", "stored", "decoded");
    const size_t shown = sections.size() <= 24 ? sections.size() : 20;
    for (size_t i = 0; i < shown; ++i) {
        const auto& s = sections[i];
        std::printf("  %-16s %-4s %12llu %12llu %12llu\n", s.name.c_str(), s.critical ? "yes" : "no",
                    static_cast<unsigned long long>(s.offset), static_cast<unsigned long long>(s.stored_size),
                    static_cast<unsigned long long>(s.decoded_size));
    }
    if (shown < sections.size()) std::printf("  ... %zu more (--json lists all)\n", sections.size() - shown);
    return 0;
}

IBVR_BAKE_COMMAND("inspect", "print what an asset holds (--json: metadata, cameras, sections)", 70,
                  [](CLI::App& sub) -> std::function<int()> {
                      auto path = std::make_shared<std::string>();
                      auto json = std::make_shared<bool>(false);
                      sub.add_flag("--json", *json,
                                   "Print JSON: metadata, cameras (eye, at, up, fov_deg or "
                                   "ortho_height, width, height), sections");
                      sub.add_option("ASSET", *path, "The .olf asset")->required();
                      return [path, json] { return runInspect(*path, *json); };
                  });

}  // namespace
}  // namespace ibvr::cli
