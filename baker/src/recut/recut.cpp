// baker/src/recut/recut.cpp: re-cutting an editable asset with new clip planes (recut.h). Everything the
// bake did after the ray caster is redone with the bake's own functions (clipMesh, the PLY round
// trip, rasteriseDepth, composeKeyView, packAsset, the depth pass of bake --depth-from-views) and the
// parameters recorded in the asset's META.
#include <ibvr/baker/recut.h>

#include "../bake/depth_from_views.h"
#include "../common/clock.h"
#include "../common/metadata_json.h"

#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/pack.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/editable.h>
#include <ibvr/formats/file_write.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>

namespace ibvr::baker {

using detail::seconds;
using formats::ImageRGBA;
using nlohmann::json;

namespace {

// META "editable" (formats/editable.h) as the baker's mesh, checked closed and manifold.
formats::Status parseEditable(std::string_view metadata, const std::string& name, Mesh* outer,
                              bool* metadata_follows_clip) {
    formats::EditableProxy e;
    if (formats::Status s = formats::parseEditableMetadata(metadata, name, &e); !s.ok()) return s;
    *outer = Mesh{};
    outer->positions = std::move(e.positions);
    outer->triangles = std::move(e.triangles);
    outer->face_flags = std::move(e.face_flags);
    outer->metadata = std::move(e.metadata);
    *metadata_follows_clip = e.metadata_follows_clip;
    return checkClosedManifold(*outer, name + ": section 'metadata': editable.outer_proxy");
}

// The depths the bake used for view `camera`: recomputed from the recorded volume box (exact
// doubles, as the staged path's views.json has them) when they round to the stored floats, else
// the stored floats.
std::vector<double> sliceDepths(const json& source, const formats::Camera& camera, const std::vector<float>& stored) {
    std::vector<double> out(stored.begin(), stored.end());
    try {
        const json& s = source.at("slices");
        const json& v = s.at("volume");
        VolumeInfo info;
        for (int a = 0; a < 3; ++a) {
            info.dims[size_t(a)] = v.at("dims").at(size_t(a)).get<int64_t>();
            info.spacing[size_t(a)] = v.at("spacing").at(size_t(a)).get<double>();
            info.origin[size_t(a)] = v.at("origin").at(size_t(a)).get<double>();
        }
        if (s.at("slices").get<int64_t>() != int64_t(stored.size())) return out;
        std::vector<double> d = evenSliceDepths(info, camera, int(stored.size()));
        if (d.size() != stored.size()) return out;
        for (size_t k = 0; k < d.size(); ++k)
            if (float(d[k]) != stored[k]) return out;
        return d;
    } catch (const json::exception&) {
        return out;
    }
}

}  // namespace

std::string recutUnavailableReason(const formats::AssetReader& reader) {
    if (!reader.hasRaySlices()) return "the asset holds no ray slices (bake it with ibvr-bake bake --editable)";
    json meta;
    if (!detail::parseUntrusted(reader.metadataJson(), &meta) || !meta.is_object() || !meta.contains("editable"))
        return "the asset holds ray slices but not the unclipped proxy (baked by an older ibvr-bake; re-bake with "
               "--editable)";
    return "";
}

namespace {

// The pack parameters the asset was baked with (META "pack"), so the re-cut packs alike.
formats::Status recordedPackParams(const json& meta, const std::string& name, PackParams* out) {
    using formats::Status;
    PackParams& pk = *out;
    try {
        const json& pack = meta.at("pack");
        pk.zstd_level = pack.at("zstd_level").get<int>();
        const json& bsp = pack.at("bsp");
        pk.bsp.candidates = bsp.at("candidates").get<uint32_t>();
        pk.bsp.sample = bsp.at("sample").get<uint32_t>();
        pk.bsp.split_weight = bsp.at("split_weight").get<double>();
        pk.bsp.epsilon = bsp.at("epsilon").get<double>();
        const json& vis = pack.at("visibility");
        pk.visibility.rel_tolerance = vis.at("rel_tolerance").get<double>();
        pk.visibility.pixel_tolerance = vis.at("pixel_tolerance").get<double>();
        // Assets packed before the field was recorded used the then default, 2 per side.
        pk.depth_scale = pack.contains("depth_scale") ? pack.at("depth_scale").get<uint32_t>() : 2;
        // Assets packed before it was recorded stored their colour losslessly.
        pk.colour_step = pack.contains("colour_step") ? pack.at("colour_step").get<uint32_t>() : 1;
    } catch (const json::exception&) {
        return Status::error(name +
                             ": section 'metadata': field 'pack': missing or malformed bake parameters "
                             "(zstd_level, depth_scale, bsp, visibility)");
    }
    if (pk.zstd_level < 1 || pk.zstd_level > 22)
        return Status::error(name + ": section 'metadata': field 'pack.zstd_level': not in 1..22");
    if (pk.depth_scale != 1 && pk.depth_scale != 2)
        return Status::error(name + ": section 'metadata': field 'pack.depth_scale': " +
                             std::to_string(pk.depth_scale) + " is not 1 or 2");
    if (pk.colour_step < 1 || pk.colour_step > 64)
        return Status::error(name + ": section 'metadata': field 'pack.colour_step': " +
                             std::to_string(pk.colour_step) + " is not in 1..64");
    return Status::success();
}

// Every key view recomposed from its stored slices on the re-cut proxy, several views at a time;
// the reader is used by one thread at a time (asset_reader.h).
formats::Status recomposeKeyViews(const formats::AssetReader& reader, const std::string& name,
                                  const RecutParams& params, const json& source, PackInput* in) {
    using formats::Status;
    PackInput& input = *in;
    auto cancelled = [&] { return params.cancel && params.cancel->load(); };
    auto progress = [&](const char* stage, uint64_t d, uint64_t n) {
        if (params.progress) params.progress(stage, d, n);
    };
    const size_t n = input.cameras.size();
    input.key_views.assign(n, {});
    if (params.keep_ray_slices) input.ray_slices.assign(n, {});
    std::vector<Status> errors(n);
    std::atomic<size_t> next{0}, done{0};
    std::mutex reader_mutex, progress_mutex;
    auto worker = [&] {
        formats::RaySliceView rv;
        std::vector<ImageRGBA> slices;
        DepthBuffer depth;
        ImageRGBA key;
        std::vector<float> content_depth;
        for (;;) {
            if (cancelled()) break;
            const size_t v = next.fetch_add(1);
            if (v >= n) break;
            {
                std::lock_guard<std::mutex> lock(reader_mutex);
                errors[v] = reader.decodeRaySlices(uint32_t(v), &rv);
            }
            if (!errors[v].ok()) continue;
            const formats::Camera& cam = input.cameras[v];
            // The slices, then the front slices where the asset has them (composeKeyView's order).
            const size_t count = rv.rgba.size();
            slices.resize(count + rv.front_rgba.size());
            std::vector<const ImageRGBA*> ptrs;
            for (size_t k = 0; k < slices.size(); ++k) {
                raySliceImage((k < count ? rv.rgba[k] : rv.front_rgba[k - count]).data(), cam.width, cam.height,
                              &slices[k]);
                ptrs.push_back(&slices[k]);
            }
            const std::vector<double> depths = sliceDepths(source, cam, rv.depths);
            rasteriseDepth(cam, input.proxy, &depth);
            std::vector<float>* want_depth = params.content_depth ? &content_depth : nullptr;
            if (Status s = composeKeyView(depth, input.proxy, depths, ptrs, KeyViewParams{}, &key, want_depth);
                !s.ok()) {
                errors[v] = Status::error(name + ": view " + std::to_string(v) + ": " + s.message);
                continue;
            }
            quantizeLikePng8(&key);
            input.key_views[v] = toKeyViewImage(key, want_depth);
            if (params.keep_ray_slices) input.ray_slices[v] = std::move(rv);
            const size_t d = done.fetch_add(1) + 1;
            std::lock_guard<std::mutex> lock(progress_mutex);
            progress("keyviews", d, n);
        }
    };
    unsigned threads = params.threads ? params.threads : std::max(1u, std::thread::hardware_concurrency());
    {
        std::vector<std::thread> pool;
        for (unsigned i = 1; i < std::min<size_t>(threads, std::max<size_t>(n, 1)); ++i) pool.emplace_back(worker);
        worker();
        for (auto& th : pool) th.join();
    }
    if (cancelled()) return Status::error("re-cut cancelled");
    for (const Status& e : errors)
        if (!e.ok()) return e;
    return Status::success();
}

}  // namespace

formats::Status recutAsset(const formats::AssetReader& reader, const std::string& name, const RecutParams& params,
                           formats::AssetData* out, RecutReport* report) {
    using formats::Status;
    RecutReport local;
    RecutReport& rep = report ? *report : local;
    rep = RecutReport{};
    const double t_start = seconds();
    auto cancelled = [&] { return params.cancel && params.cancel->load(); };
    auto progress = [&](const char* stage, uint64_t d, uint64_t n) {
        if (params.progress) params.progress(stage, d, n);
    };
    if (std::string why = recutUnavailableReason(reader); !why.empty())
        return Status::error(name + ": not editable: " + why);

    json meta;
    if (!detail::parseUntrusted(reader.metadataJson(), &meta) || !meta.is_object())
        return Status::error(name + ": section 'metadata': not a JSON object");
    Mesh outer;
    bool follows_clip = true;
    if (Status s = parseEditable(reader.metadataJson(), name, &outer, &follows_clip); !s.ok()) return s;
    PackParams pk;
    if (Status s = recordedPackParams(meta, name, &pk); !s.ok()) return s;
    const json source = meta.contains("source") && meta["source"].is_object() ? meta["source"] : json::object();

    // Proxy: the outer proxy cut as the bake cuts it, then as the staged path's PLY gives it back.
    double t = seconds();
    progress("proxy", 0, 1);
    PackInput input;
    if (Status s = cutOuterProxy(outer, params.clip, follows_clip, &input.proxy); !s.ok())
        return Status::error(name + ": " + s.message);
    if (Status s = roundTripThroughPly(&input.proxy); !s.ok()) return Status::error(name + ": " + s.message);
    rep.proxy_triangles = input.proxy.triangles.size();
    rep.seconds_proxy = seconds() - t;
    progress("proxy", 1, 1);
    if (cancelled()) return Status::error("re-cut cancelled");

    t = seconds();
    input.cameras.assign(reader.cameras().begin(), reader.cameras().end());
    json keyviews_source = source;
    // Without depth planes there is nothing for the depth pass to refine: as bake --no-depth.
    if (!params.content_depth && keyviews_source.contains("keyviews") && keyviews_source["keyviews"].is_object())
        keyviews_source["keyviews"].erase("depth_from_views");
    input.keyviews_metadata = keyviews_source.dump();
    rep.views = input.cameras.size();
    if (Status s = recomposeKeyViews(reader, name, params, source, &input); !s.ok()) return s;
    rep.seconds_keyviews = seconds() - t;

    t = seconds();
    if (params.keep_ray_slices) input.editable_metadata = meta["editable"].dump();
    pk.threads = params.threads;
    pk.progress = [&](const char* s, uint64_t d, uint64_t total) { progress(s, d, total); };
    if (params.zstd_level > 0) pk.zstd_level = params.zstd_level;
    if (Status s = packAsset(input, pk, out, nullptr); !s.ok()) return Status::error(name + ": " + s.message);
    rep.seconds_pack = seconds() - t;
    rep.seconds_total = seconds() - t_start;
    if (cancelled()) return Status::error("re-cut cancelled");
    return Status::success();
}

namespace {

// The level the packed metadata records (recutAsset already applied params.zstd_level there).
int recordedLevel(const formats::AssetData& a) {
    json meta;
    if (detail::parseUntrusted(a.metadata_json, &meta) && meta.is_object()) {
        try {
            return meta.at("pack").at("zstd_level").get<int>();
        } catch (const json::exception&) {
        }
    }
    return 19;
}

}  // namespace

namespace {

// Re-cuts `reader`'s asset, encodes it as the bake does (with the depth pass where its metadata
// asks for it, bake --depth-from-views: depth_from_views.h) and hands the bytes to `store` (keep
// them, or write a file), timing the depth pass (the views it changed compressed again included)
// and the encoding (compression, layout, store) as their stages.
template <class Store>
formats::Status recutAndStore(const formats::AssetReader& reader, const std::string& name, const RecutParams& params,
                              RecutReport* report, Store&& store) {
    formats::AssetData asset;
    RecutReport local;
    RecutReport& rep = report ? *report : local;
    if (formats::Status s = recutAsset(reader, name, params, &asset, &rep); !s.ok()) return s;
    double t = seconds();
    if (params.progress) params.progress("encode", 0, 1);
    const int level = recordedLevel(asset);
    std::vector<formats::CompressedSection> sections;
    if (formats::Status s = formats::compressAssetSections(asset, level, &sections); !s.ok())
        return formats::Status::error(name + ": " + s.message);
    asset = formats::AssetData{};
    rep.seconds_encode = seconds() - t;
    t = seconds();
    DepthFromViewsParams dp;
    dp.threads = params.threads;
    dp.cancel = params.cancel;
    dp.progress = [&](uint64_t d, uint64_t n) {
        if (params.progress) params.progress("depth", d, n);
    };
    DepthFromViewsOutcome refined;
    if (formats::Status s = finishDepthFromViews(&sections, level, {}, name, dp, &refined); !s.ok()) return s;
    if (params.cancel && params.cancel->load()) return formats::Status::error("re-cut cancelled");
    rep.depth_texels_moved = refined.texels_moved;
    rep.seconds_depth = refined.applied ? seconds() - t : 0.0;
    t = seconds();
    std::vector<uint8_t> bytes;
    if (formats::Status s = formats::layoutAsset(sections, &bytes); !s.ok())
        return formats::Status::error(name + ": " + s.message);
    sections.clear();
    if (formats::Status s = store(std::move(bytes)); !s.ok()) return s;
    if (params.progress) params.progress("encode", 1, 1);
    rep.seconds_encode += seconds() - t;
    rep.seconds_total += rep.seconds_depth + rep.seconds_encode;
    return formats::Status::success();
}

}  // namespace

std::string recutDepthSummary(const RecutReport& report) {
    if (!(report.seconds_depth > 0)) return "";
    return "depth planes refined by the neighbouring views (as baked): " + std::to_string(report.depth_texels_moved) +
           " texels took a new depth";
}

formats::Status recutAssetEncoded(const formats::AssetReader& reader, const std::string& name,
                                  const RecutParams& params, std::vector<uint8_t>* out, RecutReport* report) {
    return recutAndStore(reader, name, params, report, [&](std::vector<uint8_t> bytes) {
        *out = std::move(bytes);
        return formats::Status::success();
    });
}

formats::Status recutAssetBytes(const uint8_t* data, size_t size, const std::string& name, const RecutParams& params,
                                std::vector<uint8_t>* out, RecutReport* report) {
    formats::AssetReader reader;
    if (formats::Status s = reader.openMemory(data, size, name); !s.ok()) return s;
    return recutAssetEncoded(reader, name, params, out, report);
}

formats::Status recutAssetFile(const std::string& in_path, const std::string& out_path, const RecutParams& params,
                               RecutReport* report) {
    formats::AssetReader reader;
    if (formats::Status s = reader.openFile(in_path); !s.ok()) return s;
    return recutAndStore(reader, in_path, params, report, [&](std::vector<uint8_t> bytes) {
        return formats::writeFileAtomic(out_path, bytes.data(), bytes.size());
    });
}

}  // namespace ibvr::baker
