// baker/src/bake/bake_records.cpp: what a bake records about itself (bake_records.h).
#include "bake_records.h"

#include "../common/metadata_json.h"

#include <ibvr/baker/slice_writer.h>

#include <cmath>

namespace ibvr::baker {

using nlohmann::json;

std::string sliceMetadata(const BakeParams& p, const VolumeInfo& volume, const TransferFunction& tf) {
    json j{{"generator", "ibvr-bake bake"},
           {"volume", detail::volumeJson(volume)},
           {"tf", tf.name},
           {"tf_preset", detail::parseOr(tf.toJson(), json(tf.name))},
           {"views", p.views_spec},
           {"slices", p.slices},
           {"step", p.step}};
    if (p.shading.enabled) j["shading"] = detail::shadingJson(p.shading);
    if (p.supersample != 1) j["supersample"] = p.supersample;
    if (p.downsample == BakeParams::Downsample::Fit) j["downsample"] = "fit";
    return j.dump();
}

std::string bakeFingerprint(const BakeParams& p, const VolumeInfo& info, const TransferFunction& tf) {
    json volume = detail::parseOr(volumeFingerprint(p.volume_path, info), json::object());
    if (volume.contains("file") && volume["file"].is_object()) volume["file"].erase("mtime_ns");
    if (!p.volume_select.array.empty()) volume["array"] = p.volume_select.array;
    if (p.volume_select.level != 0) volume["level"] = p.volume_select.level;
    const ProxyParams& q = p.proxy;
    json clip = json::array();
    for (const auto& c : q.clip) clip.push_back({c[0], c[1], c[2], c[3]});
    const json proxy{{"spec", isBuiltProxySpec(p.proxy_spec) ? p.proxy_spec : std::string("file")},
                     {"iso", std::isnan(q.iso) ? json("auto") : json(q.iso)},
                     {"opacity_threshold", q.opacity_threshold},
                     {"faces", q.faces},
                     {"alpha_voxels", q.alpha_voxels},
                     {"offset_voxels", q.offset_voxels},
                     {"adapt_alpha", q.adapt_alpha},
                     {"max_attempts", q.max_attempts},
                     {"coarse_cells", q.coarse_cells},
                     {"clip", clip}};
    const PackParams& k = p.pack;
    const json pack{{"depth_scale", k.depth_scale},
                    {"colour_step", k.colour_step == kColourStepAuto ? json("auto") : json(k.colour_step)},
                    {"bsp", {k.bsp.candidates, k.bsp.sample, k.bsp.split_weight, k.bsp.epsilon}},
                    {"visibility", {k.visibility.rel_tolerance, k.visibility.pixel_tolerance}}};
    const json j{{"generator", std::string("ibvr-bake ") + IBVR_VERSION_STRING},
                 {"volume", volume},
                 {"tf", detail::parseOr(tf.toJson(), json(tf.name))},
                 {"views", p.views_spec},
                 {"fov", p.fov_deg},
                 {"size", {p.width, p.height}},
                 {"slices", p.slices},
                 {"step", p.step},
                 {"proxy", proxy},
                 {"editable", p.editable},
                 {"content_depth", p.content_depth},
                 {"pack", pack},
                 {"zstd_level", k.zstd_level}};
    if (!p.shading.enabled && p.supersample == 1)
        return j.dump();  // (fit, fit_around, fit_centres need supersample >= 2)
    json with = j;        // new keys only when used: fingerprints of earlier parts stay valid
    if (p.shading.enabled) with["shading"] = detail::shadingJson(p.shading);
    if (p.supersample != 1) with["supersample"] = p.supersample;
    if (p.downsample == BakeParams::Downsample::Fit) with["downsample"] = "fit";
    if (p.fit_around) with["fit_around"] = true;
    if (p.fit_centres) with["fit_centres"] = true;
    return with.dump();
}

}  // namespace ibvr::baker
