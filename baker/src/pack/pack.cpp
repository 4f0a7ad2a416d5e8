// baker/src/pack/pack.cpp: the BSP, visibility and metadata of an asset (pack.h).
#include <ibvr/baker/pack.h>

#include "../common/clock.h"
#include "../common/metadata_json.h"

namespace ibvr::baker {

using detail::parseOr;
using detail::seconds;
using nlohmann::json;

Status packAsset(const PackInput& input, const PackParams& params, formats::AssetData* out, PackStats* stats) {
    PackStats local;
    PackStats& st = stats ? *stats : local;
    if (input.cameras.empty()) return Status::error("pack: no key views");
    if (input.key_views.size() != input.cameras.size())
        return Status::error("pack: " + std::to_string(input.key_views.size()) + " key views for " +
                             std::to_string(input.cameras.size()) + " cameras");
    double t0 = seconds();
    if (params.progress) params.progress("bsp", 0, 1);
    BspTree tree;
    if (Status s = buildBsp(input.proxy, params.bsp, &tree); !s.ok()) return s;
    if (params.progress) params.progress("bsp", 1, 1);
    double t1 = seconds();
    VisibilityParams vp = params.visibility;
    vp.threads = params.threads;
    auto vis_progress = [&](uint64_t d, uint64_t n) {
        if (params.progress) params.progress("visibility", d, n);
    };
    formats::Visibility vis = computeVisibility(input.proxy, tree.mesh, input.cameras, vp, vis_progress);
    double t2 = seconds();
    st.seconds_bsp = t1 - t0;
    st.seconds_visibility = t2 - t1;
    st.bsp_nodes = tree.nodes.size();
    st.bsp_splits = tree.splits;
    st.triangles = tree.mesh.triangles.size();
    st.vertices = tree.mesh.positions.size();

    json bsp_meta = json::object();
    bsp_meta["candidates"] = params.bsp.candidates;
    bsp_meta["sample"] = params.bsp.sample;
    bsp_meta["split_weight"] = params.bsp.split_weight;
    bsp_meta["epsilon"] = params.bsp.epsilon;
    bsp_meta["nodes"] = tree.nodes.size();
    bsp_meta["splits"] = tree.splits;
    json pack_meta = json::object(), meta_editable;
    pack_meta["zstd_level"] = params.zstd_level;
    pack_meta["depth_scale"] = params.depth_scale;
    pack_meta["colour_step"] = params.colour_step == kColourStepAuto ? json("auto") : json(params.colour_step);
    pack_meta["bsp"] = bsp_meta;
    pack_meta["visibility"] = json{{"rel_tolerance", params.visibility.rel_tolerance},
                                   {"pixel_tolerance", params.visibility.pixel_tolerance}};
    pack_meta["editable"] = !input.ray_slices.empty();
    if (!input.ray_slices.empty() && !input.editable_metadata.empty())
        meta_editable = parseOr(input.editable_metadata, json(nullptr));
    json counts = json::object();
    counts["views"] = input.cameras.size();
    counts["proxy_triangles"] = input.proxy.triangles.size();
    counts["triangles"] = tree.mesh.triangles.size();
    counts["vertices"] = tree.mesh.positions.size();
    json meta = json::object();
    meta["tool"] = std::string("ibvr-bake ") + IBVR_VERSION_STRING;
    meta["source"] = parseOr(input.keyviews_metadata, json::object());
    meta["proxy"] =
        input.proxy.metadata.empty() ? json(nullptr) : parseOr(input.proxy.metadata, json(input.proxy.metadata));
    meta["pack"] = pack_meta;
    meta["counts"] = counts;
    if (!meta_editable.is_null()) meta["editable"] = std::move(meta_editable);
    out->metadata_json = meta.dump(2);
    out->cameras = input.cameras;
    out->proxy = toProxyMesh(tree.mesh);
    out->visibility = std::move(vis);
    out->bsp = std::move(tree.nodes);
    out->key_views = input.key_views;
    for (auto& k : out->key_views) setKeyViewStorage(params, &k);
    out->ray_slices = input.ray_slices;
    return Status::success();
}

void setKeyViewStorage(const PackParams& params, formats::KeyViewImage* k) {
    if (!k->depth.empty()) k->depth_scale = params.depth_scale;
    if (params.colour_step != kColourStepAuto) k->colour_step = params.colour_step;
}

}  // namespace ibvr::baker
