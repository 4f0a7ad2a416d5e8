// baker/src/bake/bake.cpp: the one-command bake (bake.h), an orchestrator of the stages' components:
// load, proxy (proxy.h), slices and key views view by view (raycast.h, slice_writer.h, keyviews.h,
// key_downsample.h), pack (pack.h), write. What it records about itself: bake_records.h.
#include <ibvr/baker/bake.h>

#include "../common/clock.h"
#include "../common/metadata_json.h"
#include "../common/parallel_for.h"
#include "bake_records.h"
#include "depth_from_views.h"
#include "key_downsample.h"
#include "key_fit_around.h"
#include "pending_views.h"

#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/scratch.h>
#include <ibvr/baker/slice_writer.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/olf_layout.h>
#include <ibvr/formats/view_set.h>

#include <sys/stat.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <memory>

namespace ibvr::baker {

using detail::PendingViews;
using detail::RenderedView;
using detail::seconds;
using formats::ImageRGBA;
using nlohmann::json;

namespace {

// What every stage reads: the volume, its transfer function and the key cameras.
struct BakeInputs {
    std::unique_ptr<Volume> volume;
    TransferFunction tf;
    std::vector<formats::Camera> cameras;         // the key views' cameras, as stored
    std::vector<formats::Camera> render_cameras;  // what renders them: `supersample` times the size
};

Status loadInputs(const BakeParams& p, BakeInputs* in) {
    std::error_code ec;
    if (p.slices < 1 || uint32_t(p.slices) > formats::kMaxSlicesPerView)
        return Status::paramError("slices", "slices: must be in 1.." + std::to_string(formats::kMaxSlicesPerView));
    if (!p.keep_slices_dir.empty() && !std::filesystem::is_directory(p.keep_slices_dir, ec))
        return Status::paramError("keep_slices_dir",
                                  p.keep_slices_dir + ": keep_slices_dir: not a directory (create it first)");
    if (p.supersample < 1 || p.supersample > kMaxSupersample)
        return Status::paramError("supersample", "supersample: must be in 1.." + std::to_string(kMaxSupersample));
    if (p.downsample == BakeParams::Downsample::Fit && p.supersample < 2)
        return Status::paramError("downsample",
                                  "downsample: fit needs supersample >= 2 (it fits the key view to a finer render)");
    if (p.pack.colour_step == kColourStepAuto && p.supersample < 2)
        return Status::paramError("colour_step",
                                  "colour_step: auto needs supersample 2 or more (it weighs each key view's "
                                  "rounding against its error to the finer render)");
    if (p.depth_from_views && !p.content_depth)
        return Status::paramError("depth_from_views", "depth_from_views: needs the depth planes");
    if (p.fit_around && (p.downsample != BakeParams::Downsample::Fit || !p.content_depth || !p.proxy.clip.empty()))
        return Status::paramError("fit_around",
                                  "fit_around: needs downsample fit and the depth planes, and not with clip planes "
                                  "(the renders around each key view would have to be clipped too)");
    if (p.fit_centres && p.downsample != BakeParams::Downsample::Fit)
        return Status::paramError(
            "fit_centres", "fit_centres: needs downsample fit (it fits the texel centres beside the finer render)");
    if (p.supersample != 1 && p.editable)
        return Status::paramError("supersample",
                                  "supersample: not with editable (an editable asset stores its slices at the key "
                                  "views' size, recut composes them again)");
    if (p.resume && p.keep_slices_dir.empty())
        return Status::paramError("resume",
                                  "resume: needs a keep_slices_dir (the kept slices are what a bake resumes from)");
    if (Status s = loadVolume(p.volume_path, &in->volume, {}, nullptr, p.volume_select); !s.ok()) return s;
    const VolumeInfo& info = in->volume->info();
    const std::string tf_spec = p.tf_spec.empty() ? defaultTransferFunction(info) : p.tf_spec;
    // The VolumeInfo overload, as truth, slices and proxy load it: range-relative presets (generic,
    // mri) take the volume's smallest spacing as their reference step.
    if (Status s = loadTransferFunction(tf_spec, info, &in->tf); !s.ok()) return s;
    formats::ViewSetParams vsp;
    vsp.fov_deg = p.fov_deg;
    vsp.width = p.width;
    vsp.height = p.height;
    if (Status s = formats::makeViewSet(p.views_spec, info.viewBox(), vsp, &in->cameras); !s.ok()) return s;
    in->render_cameras = in->cameras;
    for (formats::Camera& c : in->render_cameras) {
        c.width *= p.supersample;
        c.height *= p.supersample;
    }
    return Status::success();
}

// The proxy the key views are composed on, as the staged path would read it back from its PLY,
// and, for an editable asset, META "editable" of the unclipped one. First: it is cheap next to the
// slices and its errors (nothing visible, a clip removes all) should surface before minutes of
// rendering.
Status bakeProxy(const BakeParams& p, const BakeInputs& in, Mesh* proxy, std::string* editable_metadata,
                 BakeReport* rep, uint64_t* ply_bytes) {
    const VolumeInfo& info = in.volume->info();
    ProxyParams pp = p.proxy;
    if (p.editable) pp.clip.clear();  // the outer proxy unclipped, cut below as recut cuts it
    pp.threads = p.threads;
    pp.progress = [&](const char*, uint64_t d, uint64_t n) {
        if (p.progress) p.progress("proxy", d, n);
    };
    if (p.proxy_spec == "iso" || p.proxy_spec.empty()) {
        if (Status s = buildIsoProxy(*in.volume, in.tf, pp, proxy, &rep->proxy); !s.ok()) return s;
        proxy->metadata = proxyMetadata("iso", info, in.tf, pp, rep->proxy);
    } else if (p.proxy_spec == "sphere") {
        if (Status s = buildSphereProxy(*in.volume, in.tf, pp, proxy, &rep->proxy); !s.ok()) return s;
        proxy->metadata = proxyMetadata("sphere", info, in.tf, pp, rep->proxy);
    } else {
        if (Status s = loadProxyFile(p.proxy_spec, proxy); !s.ok()) return s;
        if (!pp.clip.empty())
            if (Status s = clipMesh(proxy, pp.clip); !s.ok()) return Status::error(p.proxy_spec + ": " + s.message);
        rep->proxy.final_triangles = proxy->triangles.size();
    }
    if (p.editable) {
        const bool built = isBuiltProxySpec(p.proxy_spec);
        *editable_metadata = editableMetadata(*proxy, built);
        const Mesh outer = std::move(*proxy);
        if (Status s = cutOuterProxy(outer, p.proxy.clip, built, proxy); !s.ok())
            return built ? s : Status::error(p.proxy_spec + ": " + s.message);
        rep->proxy.final_triangles = proxy->triangles.size();
    }
    return roundTripThroughPly(proxy, ply_bytes);
}

// The kept slices' writer (slice_writer.h), when the bake keeps them: the set planned with the
// bake's depths and provenance, its run id naming everything the kept bytes depend on.
std::unique_ptr<SliceSetWriter> keptSliceWriter(const BakeParams& p, const BakeInputs& in,
                                                const std::string& slice_meta, double step) {
    if (p.keep_slices_dir.empty()) return nullptr;
    std::vector<std::vector<double>> depths;
    for (const formats::Camera& c : in.render_cameras)
        depths.push_back(evenSliceDepths(in.volume->info(), c, p.slices));
    SliceSetLayout layout;
    layout.png_level = formats::kPngSmall;  // kept, so compressed harder than an intermediate set
    const json run{{"command", "bake --keep-slices"},
                   {"slices_metadata", slice_meta},
                   {"cameras", formats::camerasToJson(in.render_cameras)},
                   {"png_bits", 8},
                   {"step", step},
                   {"tf", in.tf.toJson()},
                   {"volume", volumeFingerprint(p.volume_path, in.volume->info())}};
    return std::make_unique<SliceSetWriter>(p.keep_slices_dir,
                                            planSliceSet(in.render_cameras, depths, layout, slice_meta), layout,
                                            sliceRunId(run.dump()), p.threads, p.before_write);
}

struct ViewTotals {
    double seconds_slices = 0, seconds_keys = 0, seconds_encode = 0;
    uint64_t slice_bytes = 0, key_bytes = 0;
    std::vector<uint64_t> colour_steps = std::vector<uint64_t>(kMaxAutoColourStep + 1, 0);  // with auto
    std::vector<uint8_t> colour_step_of_view;  // with auto: per view, 0 where not composed here
};

// Renders (or, resuming, reads back) view v's slices and front slices, quantised as their PNGs are;
// keeps them for an editable asset.
Status renderView(const BakeParams& p, const BakeInputs& in, RayCaster& caster, SliceSetWriter* kept, size_t v,
                  PackInput* input, ViewTotals* totals, RenderedView* out) {
    const double a = seconds();
    out->view = v;
    out->depths = evenSliceDepths(in.volume->info(), in.render_cameras[v], p.slices);
    std::string why;
    // A kept view that checks out is read back: its PNGs hold exactly what quantizeLikePng8
    // makes of the render, so the key view composed from them is the same.
    const bool resumed = kept && p.resume && kept->checkView(v, &why, &out->slices, &out->fronts);
    if (p.resume && !resumed && why != "no progress record")
        std::fprintf(stderr, "ibvr-bake: bake: kept view %zu: %s; rendering it again\n", v, why.c_str());
    if (!resumed) {
        RenderStats rs;
        if (Status s = caster.renderSlices(in.render_cameras[v], out->depths, &out->slices, &rs, &out->fronts); !s.ok())
            return s;
        if (kept)
            if (Status s = kept->writeView(v, out->slices, out->fronts); !s.ok()) return s;
    }
    // With fit_around, the renders around the view at the stored size, rounded as the slices are
    // (so that a view that waits for the proxy as 8-bit bytes composes to the same key view).
    out->around.clear();
    if (p.fit_around) {
        const std::vector<formats::Camera> around = fitAroundCameras(in.cameras, v);
        out->around.resize(around.size());
        for (size_t k = 0; k < around.size(); ++k) {
            RenderStats rs;
            if (Status s = caster.renderTruth(around[k], &out->around[k], &rs); !s.ok()) return s;
        }
    }
    // With fit_centres, the view's slices at the stored size too: its key view composed from them
    // is the point-sampled one the texel centres are fitted to.
    if (p.fit_centres) {
        RenderStats rs;
        if (Status s = caster.renderSlices(in.cameras[v], out->depths, &out->centre_slices, &rs, &out->centre_fronts);
            !s.ok())
            return s;
    } else {
        out->centre_slices.clear();
        out->centre_fronts.clear();
    }
    std::vector<ImageRGBA*> images;
    for (auto* set : {&out->slices, &out->fronts})
        for (ImageRGBA& img : *set) {
            images.push_back(&img);
            totals->slice_bytes += img.rgba.size();  // 8-bit RGBA bytes: one per float channel
        }
    for (auto* set : {&out->centre_slices, &out->centre_fronts, &out->around})
        for (ImageRGBA& img : *set) images.push_back(&img);
    detail::parallelFor(images.size(), p.threads, [&](size_t i) { quantizeLikePng8(images[i]); });
    if (p.editable) {
        formats::RaySliceView& rv = input->ray_slices[v];
        for (size_t k = 0; k < out->slices.size(); ++k) {
            rv.depths.push_back(float(out->depths[k]));
            rv.rgba.push_back(raySliceBytes(out->slices[k]));
        }
        for (const ImageRGBA& f : out->fronts) rv.front_rgba.push_back(raySliceBytes(f));
    }
    totals->seconds_slices += seconds() - a;
    return Status::success();
}

// The key view of `slices` and `fronts` (rendered from `camera` at `depths`) at the proxy's depth,
// and its content depth where `content_depth` is given.
Status composeSlices(const formats::Camera& camera, const Mesh& proxy, const std::vector<double>& depths,
                     const std::vector<ImageRGBA>& slices, const std::vector<ImageRGBA>& fronts, ImageRGBA* out,
                     std::vector<float>* content_depth) {
    DepthBuffer depth;
    rasteriseDepth(camera, proxy, &depth);
    std::vector<const ImageRGBA*> ptrs;  // the slices, then the front slices
    for (const auto& s : slices) ptrs.push_back(&s);
    for (const auto& f : fronts) ptrs.push_back(&f);
    return composeKeyView(depth, proxy, depths, ptrs, KeyViewParams{}, out, content_depth);
}

// The key view of a rendered view at the proxy's depth.
Status composeView(const BakeParams& p, const BakeInputs& in, const RenderedView& r, PackInput* input,
                   ViewTotals* totals) {
    const double b = seconds();
    ImageRGBA key;
    std::vector<float> content_depth;
    std::vector<float>* want_depth = p.content_depth ? &content_depth : nullptr;
    if (Status s =
            composeSlices(in.render_cameras[r.view], input->proxy, r.depths, r.slices, r.fronts, &key, want_depth);
        !s.ok())
        return s;
    const bool fit = p.downsample == BakeParams::Downsample::Fit;
    const bool choose_step = p.pack.colour_step == kColourStepAuto;
    ImageRGBA fine;
    if (choose_step || p.fit_around || p.fit_centres) fine = key;
    if (p.supersample != 1) downsampleKeyView(p.supersample, fit, &key, want_depth);
    if (p.fit_around || p.fit_centres) {
        KeyRefit extra;
        ImageRGBA centres;
        if (p.fit_centres) {
            // The key view a bake without supersampling stores, from the slices at the stored size.
            if (Status s = composeSlices(in.cameras[r.view], input->proxy, r.depths, r.centre_slices, r.centre_fronts,
                                         &centres, nullptr);
                !s.ok())
                return s;
            extra.centres = &centres;
        }
        std::vector<formats::Camera> around;
        if (p.fit_around && want_depth) {
            around = fitAroundCameras(in.cameras, r.view);
            extra.around_cameras = &around;
            extra.around = &r.around;
            extra.depth = want_depth;
        }
        refitKeyView(in.cameras[r.view], fine, p.supersample, extra, p.threads, &key);
    }
    if (!fit) quantizeLikePng8(&key);  // a fitted view is stored signed (toKeyViewImage rounds it)
    input->key_views[r.view] = toKeyViewImage(key, want_depth, fit);
    if (choose_step) {
        const uint32_t q = chooseColourStep(fine, p.supersample, input->key_views[r.view]);
        input->key_views[r.view].colour_step = q;
        totals->colour_steps[q] += 1;
        totals->colour_step_of_view[r.view] = uint8_t(q);
    }
    totals->key_bytes += input->key_views[r.view].rgba.size();
    totals->seconds_keys += seconds() - b;
    return Status::success();
}

// Where bakeViews gets a proxy it does not have yet: (wait, ply, editable metadata, ready).
using ProxySource = decltype(BakeParams::fetch_proxy);

// The proxy another thread or process builds, as the PLY round trip gives it.
Status takeFetchedProxy(const std::string& ply, const std::string& editable_metadata, PackInput* input) {
    input->proxy = Mesh{};
    if (Status s = parseMesh(reinterpret_cast<const uint8_t*>(ply.data()), ply.size(), "proxy", MeshFileFormat::Ply,
                             &input->proxy);
        !s.ok())
        return s;
    compactVertices(&input->proxy);
    input->editable_metadata = editable_metadata;
    return checkClosedManifold(input->proxy, "proxy");
}

// Slices -> key views, view by view (the slices of one view live only while it is composed). Front
// slices always: the key views' content depth comes from them, and so do clipped key views (also
// later ones: kept slices may be cut by `proxy --clip`, editable assets by recut). With a `source`
// the proxy arrives while the views render: until it does, rendered views wait in memory as 8-bit
// bytes (PendingViews; up to kPendingBytes, then the bake waits for it).
// With `sections` (a part), each view's sections are compressed as soon as it is composed, so that
// a balanced job (p.next_view) balances that work too.
Status bakeViews(const BakeParams& p, const BakeInputs& in, RayCaster& caster, SliceSetWriter* kept,
                 const ProxySource& source, PackInput* input, ViewTotals* totals, std::vector<uint8_t>* rendered,
                 std::vector<formats::CompressedSection>* sections) {
    constexpr uint64_t kPendingBytes = uint64_t(1) << 30;
    const size_t views = in.cameras.size();
    const ShardSpec& shard = p.shard;
    size_t done = 0, owned = 0;
    for (size_t v = 0; v < views; ++v) owned += shard.owns(v) ? 1 : 0;
    rendered->assign(views, 0);
    totals->colour_step_of_view.assign(views, 0);
    input->key_views.resize(views);
    // Views another shard owns stay empty here, of the kind the owned ones are (an asset's key
    // views are all signed or none is).
    for (auto& k : input->key_views) k.signed_texels = p.downsample == BakeParams::Downsample::Fit;
    if (p.editable) input->ray_slices.resize(views);
    bool have_proxy = !source;
    formats::ViewSectionCompressor compressor(p.pack.zstd_level);
    auto compose = [&](const RenderedView& r) -> Status {
        if (Status s = composeView(p, in, r, input, totals); !s.ok()) return s;
        if (!sections) return Status::success();
        const double t = seconds();
        formats::KeyViewImage& k = input->key_views[r.view];
        setKeyViewStorage(p.pack, &k);
        sections->emplace_back();
        if (Status s = compressor.keyView(k, uint32_t(r.view), &sections->back()); !s.ok()) return s;
        if (p.editable) {
            sections->emplace_back();
            if (Status s = compressor.raySlices(input->ray_slices[r.view], in.cameras[r.view], uint32_t(r.view),
                                                &sections->back());
                !s.ok())
                return s;
        }
        totals->seconds_encode += seconds() - t;
        return Status::success();
    };
    PendingViews pending(kPendingBytes);
    auto fetch = [&](bool wait) -> Status {
        std::string ply, meta;
        bool ready = false;
        if (Status s = source(wait, &ply, &meta, &ready); !s.ok()) return s;
        if (!ready) return Status::success();
        if (Status s = takeFetchedProxy(ply, meta, input); !s.ok()) return s;
        have_proxy = true;
        return pending.drain(compose);
    };
    // Every view starts as a valid empty placeholder (part.h keeps only the views rendered here).
    for (size_t v = 0; v < views; ++v) {
        input->key_views[v].width = in.cameras[v].width;
        input->key_views[v].height = in.cameras[v].height;
    }
    size_t next_owned = 0;
    auto next = [&](size_t* v) {
        if (p.next_view) return p.next_view(views, v) && *v < views;
        while (next_owned < views && !shard.owns(next_owned)) ++next_owned;
        *v = next_owned++;
        return *v < views;
    };
    // A view is composed (and, for a part, compressed) on a thread of its own while the next one
    // renders: the renderer keeps every core busy and composing is serial, so done in between it
    // left cores idle. One view at a time, in the order they render, so the key views and the order
    // of the sections are the same. Not with --threads 1, nor for views whose float images exceed
    // kOverlapBytes (two of them are alive at once).
    constexpr uint64_t kOverlapBytes = uint64_t(512) << 20;
    uint64_t view_bytes = 0;
    for (const formats::Camera& c : in.render_cameras)
        view_bytes = std::max(view_bytes, uint64_t(c.width) * c.height * sizeof(float) * 4 * 2 * uint64_t(p.slices));
    const bool overlap = p.threads != 1 && view_bytes <= kOverlapBytes;
    auto r = std::make_unique<RenderedView>();
    // The view being composed; `composing`, declared after it, is destroyed first (and waits).
    std::unique_ptr<RenderedView> composing_view;
    std::future<Status> composing;
    auto settle = [&]() -> Status { return composing.valid() ? composing.get() : Status::success(); };
    for (size_t v = 0; next(&v);) {
        if ((*rendered)[v]) continue;
        (*rendered)[v] = 1;
        if (Status s = renderView(p, in, caster, kept, v, input, totals, r.get()); !s.ok()) return s;
        if (!have_proxy && !pending.add(*r))
            if (Status s = fetch(true); !s.ok()) return s;  // no room left: wait for the proxy
        if (have_proxy && overlap) {
            if (Status s = settle(); !s.ok()) return s;
            std::swap(composing_view, r);
            composing =
                std::async(std::launch::async, [&compose, view = composing_view.get()] { return compose(*view); });
            if (!r) r = std::make_unique<RenderedView>();
        } else if (have_proxy) {
            if (Status s = compose(*r); !s.ok()) return s;
        } else if (Status s = fetch(false); !s.ok()) {
            return s;
        }
        if (p.progress) p.progress("slices", ++done, std::max(owned, done));
    }
    if (Status s = settle(); !s.ok()) return s;
    if (!have_proxy)
        if (Status s = fetch(true); !s.ok()) return s;
    return kept ? kept->finish() : Status::success();
}

}  // namespace

std::string defaultTransferFunction(const VolumeInfo& info) {
    return (info.value_max > 1000 || info.value_min < -500) ? "ct-bone" : "generic";
}

namespace {

// A process of a balanced job (p.next_view) other than shard 0: its part holds views only (shard 0
// packs the shared sections and the visibility of every view).
bool sendsViewsOnly(const BakeParams& p) { return p.next_view && p.shard.index != 0; }

// Every stage up to the packed asset: the views outside p.shard stay placeholders. `fingerprint`
// (may be null): bakeFingerprint of the inputs. `rendered[v]`: view v was rendered here. With
// `early_shared` (a part) on shard 0 of a job that balances its views (p.next_view), the asset's
// shared sections are packed and compressed right after the proxy, before the views, into
// *early_shared: the other processes take more views meanwhile, and this one's work after its
// views is only theirs (mpi_bake.cpp).
Status bakeData(const BakeParams& p, BakeReport& rep, formats::AssetData* asset, std::string* fingerprint,
                std::vector<uint8_t>* rendered, std::vector<formats::CompressedSection>* early_shared,
                std::vector<formats::CompressedSection>* view_sections) {
    double t = seconds();
    auto stage = [&](const char* name, uint64_t bytes) {
        const double now = seconds();
        rep.stages.push_back({name, now - t, bytes});
        t = now;
    };
    if (p.shard.count > 1 && (!p.keep_slices_dir.empty() || p.resume))
        return Status::paramError("shard", "shard: --keep-slices and --resume are for one-process bakes");

    BakeInputs in;
    if (Status s = loadInputs(p, &in); !s.ok()) return s;
    rep.tf_name = in.tf.name;
    rep.views = in.cameras.size();
    if (fingerprint) *fingerprint = bakeFingerprint(p, in.volume->info(), in.tf);
    stage("load", in.volume->info().voxelCount() * scalarTypeSize(in.volume->info().source_type));

    PackInput input;
    uint64_t ply_bytes = 0;
    const ProxySource& source = p.fetch_proxy;
    // First, when this process builds it: it is cheap next to the slices and its errors (nothing
    // visible, a clip removes all) should surface before minutes of rendering. A job that shares it
    // (MPI) gets the outcome at once, failure included, so that no process waits for ever.
    if (!source) {
        Status s = bakeProxy(p, in, &input.proxy, &input.editable_metadata, &rep, &ply_bytes);
        if (p.share_proxy) p.share_proxy(s, s.ok() ? encodePly(input.proxy) : std::string(), input.editable_metadata);
        if (!s.ok()) return s;
        stage("proxy", ply_bytes);
    }

    RenderParams rp;
    rp.step = p.step;
    rp.threads = p.threads;
    rp.shading = p.shading;
    std::unique_ptr<RayCaster> caster;
    if (Status s = RayCaster::create(*in.volume, in.tf, rp, &caster); !s.ok()) return s;
    stage("bricks", caster->brickBytes());
    const std::string slice_meta = sliceMetadata(p, in.volume->info(), in.tf);
    std::unique_ptr<SliceSetWriter> kept = keptSliceWriter(p, in, slice_meta, caster->step());
    if (kept)
        if (Status s = kept->prepare(); !s.ok()) return s;
    input.cameras = in.cameras;
    json keyviews_meta = json::parse(keyviewsMetadata(slice_meta));
    if (p.depth_from_views) keyviews_meta["keyviews"]["depth_from_views"] = true;
    if (p.fit_around) keyviews_meta["keyviews"]["fit_around"] = true;
    if (p.fit_centres) keyviews_meta["keyviews"]["fit_centres"] = true;
    input.keyviews_metadata = keyviews_meta.dump();
    PackParams pk = p.pack;
    pk.threads = p.threads;
    pk.progress = p.progress;
    pk.visibility.view_offset = p.shard.index;
    pk.visibility.view_stride = p.shard.count;
    if (p.next_view) {  // views balanced at run time: shard 0 computes every view's bits, the others none
        pk.visibility.view_offset = p.shard.index == 0 ? 0 : uint32_t(in.cameras.size());
        pk.visibility.view_stride = 1;
    }
    const bool pack_early = early_shared && p.next_view && p.shard.index == 0 && !source;
    formats::AssetData early;
    if (pack_early) {
        PackInput placeholders = input;
        placeholders.key_views.resize(in.cameras.size());
        for (size_t v = 0; v < in.cameras.size(); ++v) {
            placeholders.key_views[v].width = in.cameras[v].width;
            placeholders.key_views[v].height = in.cameras[v].height;
            placeholders.key_views[v].signed_texels = p.downsample == BakeParams::Downsample::Fit;
        }
        if (p.editable) placeholders.ray_slices.resize(in.cameras.size());
        if (Status s = packAsset(placeholders, pk, &early, &rep.pack); !s.ok()) return s;
        rep.stages.push_back({"bsp", rep.pack.seconds_bsp, rep.pack.bsp_nodes * sizeof(formats::BspNode)});
        rep.stages.push_back({"visibility", rep.pack.seconds_visibility, early.visibility.bits.size() * 8});
        const double t_shared = seconds();
        auto shared = [](uint32_t type, uint32_t) {
            return type != formats::layout::kTypeKeyView && type != formats::layout::kTypeRaySlices;
        };
        if (Status s = formats::compressAssetSections(early, p.pack.zstd_level, early_shared, shared); !s.ok())
            return s;
        uint64_t bytes = 0;
        for (const auto& c : *early_shared) bytes += c.frame.size();
        rep.stages.push_back({"encode shared", seconds() - t_shared, bytes});
        t = seconds();
    }
    ViewTotals totals;
    if (Status s = bakeViews(p, in, *caster, kept.get(), source, &input, &totals, rendered, view_sections); !s.ok())
        return s;
    rep.stages.push_back({"slices", totals.seconds_slices, totals.slice_bytes});
    rep.stages.push_back({"keyviews", totals.seconds_keys, totals.key_bytes});
    if (p.pack.colour_step == kColourStepAuto) {
        rep.colour_steps = totals.colour_steps;
        rep.colour_step_of_view = totals.colour_step_of_view;
    }
    if (view_sections) {
        uint64_t bytes = 0;
        for (const auto& c : *view_sections) bytes += c.frame.size();
        rep.stages.push_back({"encode views", totals.seconds_encode, bytes});
    }

    if (pack_early) {  // the shared sections are done: only the views change
        early.key_views = input.key_views;
        for (auto& k : early.key_views) setKeyViewStorage(pk, &k);
        early.ray_slices = input.ray_slices;
        *asset = std::move(early);
        return Status::success();
    }
    if (sendsViewsOnly(p)) {
        asset->key_views = std::move(input.key_views);
        return Status::success();
    }
    if (Status s = packAsset(input, pk, asset, &rep.pack); !s.ok()) return s;
    rep.stages.push_back({"bsp", rep.pack.seconds_bsp, rep.pack.bsp_nodes * sizeof(formats::BspNode)});
    rep.stages.push_back({"visibility", rep.pack.seconds_visibility, asset->visibility.bits.size() * 8});
    return Status::success();
}

DepthFromViewsParams depthFromViewsParams(const BakeParams& p) {
    DepthFromViewsParams dp;
    dp.threads = p.threads;
    dp.progress = [progress = p.progress](uint64_t d, uint64_t n) {
        if (progress) progress("depth", d, n);
    };
    return dp;
}

}  // namespace

Status bakeAsset(const std::string& out_path, const BakeParams& p, BakeReport* report) {
    BakeReport local;
    BakeReport& rep = report ? *report : local;
    rep = BakeReport{};
    if (p.shard.count != 1)
        return Status::paramError("shard", "shard: bakeAsset bakes the whole asset; use bakePart for a shard");
    formats::AssetData asset;
    std::vector<uint8_t> rendered;
    if (Status s = bakeData(p, rep, &asset, nullptr, &rendered, nullptr, nullptr); !s.ok()) return s;
    double t = seconds();
    if (p.depth_from_views) {  // from the views as stored, as a merge does (depth_from_views.h)
        std::vector<formats::CompressedSection> sections;
        if (Status s = formats::compressAssetSections(asset, p.pack.zstd_level, &sections); !s.ok()) return s;
        asset = formats::AssetData{};
        DepthFromViewsOutcome done;
        if (Status s = finishDepthFromViews(&sections, p.pack.zstd_level, {}, out_path, depthFromViewsParams(p), &done);
            !s.ok())
            return s;
        rep.depth_texels_moved = done.texels_moved;
        rep.stages.push_back({"depth", seconds() - t, rep.depth_texels_moved * sizeof(float)});
        t = seconds();
        if (p.progress) p.progress("write", 0, 1);
        std::vector<uint8_t> bytes;
        if (Status s = formats::layoutAsset(sections, &bytes); !s.ok()) return s;
        if (Status s = formats::writeFileAtomic(out_path, bytes.data(), bytes.size()); !s.ok()) return s;
    } else {
        if (p.progress) p.progress("write", 0, 1);
        if (Status s = formats::writeAsset(out_path, asset, p.pack.zstd_level); !s.ok()) return s;
    }
    struct stat st {};
    rep.asset_bytes = ::stat(out_path.c_str(), &st) == 0 ? uint64_t(st.st_size) : 0;
    rep.stages.push_back({"write", seconds() - t, rep.asset_bytes});
    if (p.progress) p.progress("write", 1, 1);
    return Status::success();
}

Status bakePart(const BakeParams& p, BakePart* part, BakeReport* report) {
    BakeReport local;
    BakeReport& rep = report ? *report : local;
    rep = BakeReport{};
    *part = BakePart{};
    formats::AssetData asset;
    std::vector<uint8_t> rendered;
    std::vector<formats::CompressedSection> early, views;
    if (Status s = bakeData(p, rep, &asset, &part->header, &rendered, &early, &views); !s.ok()) return s;
    const double t = seconds();
    if (p.progress) p.progress("encode", 0, 1);
    // The views rendered here (compressed as they were done); the shared sections and the visibility
    // on every shard of a part file (merge checks that they agree), on shard 0 only in a balanced job
    // (MergeViews::AnyShard). Compressing the asset also validates all of it.
    const bool shared_here = p.next_view ? (p.shard.index == 0 && early.empty()) : true;
    auto want = [&](uint32_t type, uint32_t) {
        const bool view = type == formats::layout::kTypeKeyView || type == formats::layout::kTypeRaySlices;
        return !view && shared_here;
    };
    std::vector<formats::CompressedSection> shared;
    // Such a process has no shared sections to check (bakeData packs none there).
    if (!sendsViewsOnly(p))
        if (Status s = formats::compressAssetSections(asset, p.pack.zstd_level, &shared, want); !s.ok()) return s;
    part->shard = p.shard;
    part->sections = early.empty() ? std::move(shared) : std::move(early);
    for (formats::CompressedSection& s : views) part->sections.push_back(std::move(s));
    uint64_t bytes = 0;
    for (const auto& s : part->sections) bytes += s.frame.size();
    rep.asset_bytes = bytes;
    rep.stages.push_back({"encode", seconds() - t, bytes});
    if (p.progress) p.progress("encode", 1, 1);
    return Status::success();
}

}  // namespace ibvr::baker
