// baker/src/bake.cpp: packing (key views + proxy -> AssetData) and the one-command bake (bake.h).
#include <ibvr/baker/bake.h>

#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/mesh_io.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/recut.h>
#include <ibvr/baker/slice_progress.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/view_set.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/asset_writer.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <sys/stat.h>
#include <thread>

namespace ibvr::baker {

using nlohmann::json;
using formats::ImageRGBA;

namespace {

double seconds() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// Same rounding as formats/src/png_io.cpp (round half up, never truncate; NaN and negatives to 0).
inline uint32_t quantize(float v, uint32_t max) {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return max;
    return uint32_t(std::floor(double(v) * max + 0.5));
}

json parseOr(const std::string& text, json fallback) {
    json j = json::parse(text, nullptr, false);
    return j.is_discarded() ? fallback : j;
}

json volumeJson(const VolumeInfo& v) {
    const auto lo = v.boxMin(), hi = v.boxMax();
    return json{{"source", v.source},
                {"dims", {v.dims[0], v.dims[1], v.dims[2]}},
                {"spacing", {v.spacing[0], v.spacing[1], v.spacing[2]}},
                {"origin", {v.origin[0], v.origin[1], v.origin[2]}},
                {"box_min", {lo[0], lo[1], lo[2]}},
                {"box_max", {hi[0], hi[1], hi[2]}},
                {"type", scalarTypeName(v.source_type)},
                {"value_range", {v.value_min, v.value_max}}};
}

json clipJson(const std::vector<std::array<double, 4>>& clip) {
    json c = json::array();
    for (const auto& p : clip) c.push_back({p[0], p[1], p[2], p[3]});
    return c;
}

bool isDirectory(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

} // namespace

void quantizeLikePng8(ImageRGBA* image) {
    const size_t n = image->rgba.size() / 4;
    const float inv = 1.0f / 255.0f;
    for (size_t i = 0; i < n; ++i) {
        float* p = &image->rgba[i * 4];
        const float a = p[3];
        uint32_t q[4];
        for (int c = 0; c < 3; ++c) q[c] = a > 0.0f ? quantize(p[c] / a, 255) : 0;
        q[3] = quantize(a, 255);
        float v[4];
        for (int c = 0; c < 4; ++c) v[c] = float(q[c]) * inv;
        for (int c = 0; c < 3; ++c) p[c] = v[c] * v[3];
        p[3] = v[3];
    }
}

formats::KeyViewImage toKeyViewImage(const ImageRGBA& image, const std::vector<float>* depth) {
    formats::KeyViewImage kv;
    kv.width = image.width;
    kv.height = image.height;
    const size_t n = size_t(image.width) * image.height;
    std::vector<uint8_t> full(n * 4);
    uint32_t x0 = image.width, y0 = image.height, x1 = 0, y1 = 0;
    for (uint32_t y = 0; y < image.height; ++y)
        for (uint32_t x = 0; x < image.width; ++x) {
            const size_t i = size_t(y) * image.width + x;
            bool any = false;
            for (int c = 0; c < 4; ++c) {
                full[i * 4 + size_t(c)] = uint8_t(quantize(image.rgba[i * 4 + size_t(c)], 255));
                any |= full[i * 4 + size_t(c)] != 0;
            }
            if (any) {
                x0 = std::min(x0, x);
                y0 = std::min(y0, y);
                x1 = std::max(x1, x + 1);
                y1 = std::max(y1, y + 1);
            }
        }
    if (x0 >= x1) return kv;  // transparent view: 0 x 0 crop
    kv.crop_x = x0;
    kv.crop_y = y0;
    kv.crop_w = x1 - x0;
    kv.crop_h = y1 - y0;
    kv.rgba.resize(size_t(kv.crop_w) * kv.crop_h * 4);
    for (uint32_t y = 0; y < kv.crop_h; ++y)
        std::copy_n(&full[(size_t(y0 + y) * image.width + x0) * 4], size_t(kv.crop_w) * 4,
                    &kv.rgba[size_t(y) * kv.crop_w * 4]);
    if (depth && depth->size() == n) {
        kv.depth.assign(size_t(kv.crop_w) * kv.crop_h, 0.0f);
        bool any = false;
        for (uint32_t y = 0; y < kv.crop_h; ++y)
            for (uint32_t x = 0; x < kv.crop_w; ++x) {
                const size_t src = size_t(y0 + y) * image.width + x0 + x, dst = size_t(y) * kv.crop_w + x;
                const uint8_t* p = &kv.rgba[dst * 4];
                const float z = (*depth)[src];
                if ((p[0] | p[1] | p[2] | p[3]) != 0 && z > 0.0f && std::isfinite(z)) {
                    kv.depth[dst] = z;
                    any = true;
                }
            }
        if (!any) kv.depth.clear();
    }
    return kv;
}

Status loadProxyFile(const std::string& path, Mesh* out) {
    Mesh mesh;
    if (Status s = readMesh(path, &mesh); !s.ok()) return s;
    compactVertices(&mesh);
    if (signedVolume(mesh) < 0) flipOrientation(&mesh);
    if (Status s = checkClosedManifold(mesh, path); !s.ok()) return s;
    *out = std::move(mesh);
    return Status::success();
}

std::string proxyMetadata(const std::string& kind, const VolumeInfo& volume, const TransferFunction& tf,
                          const ProxyParams& params, const ProxyReport& report) {
    json j{{"kind", kind},
           {"volume", volumeJson(volume)},
           {"tf", tf.name},
           {"iso", report.iso},
           {"opacity_threshold", params.opacity_threshold},
           {"faces_target", params.faces},
           {"alpha_voxels", params.alpha_voxels},
           {"alpha", report.alpha},
           {"offset", report.offset},
           {"clip", clipJson(params.clip)},
           {"triangles", report.final_triangles}};
    return j.dump();
}

std::string sliceMetadata(const VolumeInfo& volume, const TransferFunction& tf, const std::string& views_spec,
                          int slices, double step) {
    json j{{"generator", "ibvr-bake bake"},
           {"volume", volumeJson(volume)},
           {"tf", tf.name},
           {"tf_preset", parseOr(tf.toJson(), json(tf.name))},
           {"views", views_spec},
           {"slices", slices},
           {"step", step}};
    return j.dump();
}

std::string keyviewsMetadata(const std::string& slices_metadata) {
    json j{{"slices", parseOr(slices_metadata, json(slices_metadata))},
           {"keyviews", {{"png_bits", 8}, {"exact_outer_faces", true}, {"depth", "image-aligned, front-most"}}}};
    return j.dump();
}

Status writeKeyViewsMetadata(const std::string& dir, const std::string& slices_metadata) {
    const std::string text = keyviewsMetadata(slices_metadata) + "\n";
    return formats::writeFileAtomic(dir + "/keyviews.json", text.data(), text.size());
}

Status readKeyViewDir(const std::string& dir, unsigned threads, PackInput* out,
                      const std::function<void(uint64_t, uint64_t)>& progress) {
    std::vector<uint8_t> bytes;
    const std::string views_path = dir + "/views.json";
    if (Status s = formats::readFileCapped(views_path, 64ull << 20, &bytes); !s.ok()) return s;
    if (Status s = formats::camerasFromJson(std::string(bytes.begin(), bytes.end()), views_path, &out->cameras);
        !s.ok())
        return s;
    const std::string meta_path = dir + "/keyviews.json";
    bytes.clear();
    out->keyviews_metadata = "{}";
    struct stat st {};
    if (::stat(meta_path.c_str(), &st) == 0) {
        if (Status s = formats::readFileCapped(meta_path, 16ull << 20, &bytes); !s.ok()) return s;
        json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
        if (j.is_discarded() || !j.is_object()) return Status::error(meta_path + ": not a JSON object");
        out->keyviews_metadata = j.dump();
    }
    const size_t n = out->cameras.size();
    out->key_views.assign(n, {});
    std::vector<Status> errors(n);
    std::atomic<size_t> next{0}, done{0};
    std::mutex progress_mutex;
    // Depth files go with every view or none (keyviews writes them when the slices had fronts).
    char first_depth[40];
    std::snprintf(first_depth, sizeof first_depth, "/view_%04d_depth.png", 0);
    const bool with_depth = n > 0 && ::stat((dir + first_depth).c_str(), &st) == 0;
    auto worker = [&] {
        ImageRGBA img;
        std::vector<float> depth;
        for (;;) {
            const size_t v = next.fetch_add(1);
            if (v >= n) break;
            char name[40];
            std::snprintf(name, sizeof name, "/view_%04zu.png", v);
            const std::string path = dir + name;
            Status s = formats::readPngRGBA(path, &img);
            if (s.ok() && with_depth) {
                std::snprintf(name, sizeof name, "/view_%04zu_depth.png", v);
                s = formats::readDepthPng(dir + name, out->cameras[v].width, out->cameras[v].height, &depth);
            }
            if (s.ok() && (img.width != out->cameras[v].width || img.height != out->cameras[v].height))
                s = Status::error(path + ": size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                                  " differs from its camera's " + std::to_string(out->cameras[v].width) + "x" +
                                  std::to_string(out->cameras[v].height));
            if (!s.ok()) {
                errors[v] = s;
                continue;
            }
            out->key_views[v] = toKeyViewImage(img, with_depth ? &depth : nullptr);
            const size_t d = done.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(d, n);
            }
        }
    };
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::min<size_t>(threads, std::max<size_t>(n, 1)); ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    for (const Status& e : errors)
        if (!e.ok()) return e;
    return Status::success();
}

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
    meta["proxy"] = input.proxy.metadata.empty() ? json(nullptr) : parseOr(input.proxy.metadata, json(input.proxy.metadata));
    meta["pack"] = pack_meta;
    meta["counts"] = counts;
    if (!meta_editable.is_null()) meta["editable"] = std::move(meta_editable);
    out->metadata_json = meta.dump(2);
    out->cameras = input.cameras;
    out->proxy = toProxyMesh(tree.mesh);
    out->visibility = std::move(vis);
    out->bsp = std::move(tree.nodes);
    out->key_views = input.key_views;
    for (auto& k : out->key_views)
        if (!k.depth.empty()) k.depth_scale = params.depth_scale;
    out->ray_slices = input.ray_slices;
    return Status::success();
}

std::string defaultTransferFunction(const VolumeInfo& info) {
    return (info.value_max > 1000 || info.value_min < -500) ? "ct-bone" : "generic";
}

Status bakeAsset(const std::string& out_path, const BakeParams& p, BakeReport* report) {
    BakeReport local;
    BakeReport& rep = report ? *report : local;
    rep = BakeReport{};
    auto progress = [&](const char* stage, uint64_t d, uint64_t n) {
        if (p.progress) p.progress(stage, d, n);
    };
    double t = seconds();
    auto stage = [&](const char* name, uint64_t bytes) {
        double now = seconds();
        rep.stages.push_back({name, now - t, bytes});
        t = now;
    };

    std::unique_ptr<Volume> volume;
    if (Status s = loadVolume(p.volume_path, &volume); !s.ok()) return s;
    const VolumeInfo& info = volume->info();
    TransferFunction tf;
    const std::string tf_spec = p.tf_spec.empty() ? defaultTransferFunction(info) : p.tf_spec;
    if (Status s = loadTransferFunction(tf_spec, info.value_min, info.value_max, &tf); !s.ok()) return s;
    rep.tf_name = tf.name;
    std::vector<formats::Camera> cameras;
    formats::ViewSetParams vsp;
    vsp.fov_deg = p.fov_deg;
    vsp.width = p.width;
    vsp.height = p.height;
    if (Status s = formats::makeViewSet(p.views_spec, info.viewBox(), vsp, &cameras); !s.ok()) return s;
    rep.views = cameras.size();
    if (p.slices < 1 || p.slices > 1024) return Status::paramError("slices", "slices: must be in 1..1024");
    if (!p.keep_slices_dir.empty() && !isDirectory(p.keep_slices_dir))
        return Status::paramError("keep_slices_dir", p.keep_slices_dir + ": keep_slices_dir: not a directory (create it first)");
    if (p.resume && p.keep_slices_dir.empty())
        return Status::paramError("resume", "resume: needs a keep_slices_dir (the kept slices are what a bake resumes from)");
    stage("load", info.voxelCount() * 4);

    // Proxy first: it is cheap next to the slices and its errors (nothing visible, clip removes all)
    // should surface before minutes of rendering.
    Mesh proxy;
    ProxyParams pp = p.proxy;
    // Editable: build the outer proxy unclipped, keep it in the asset, and cut it as recut does.
    if (p.editable) pp.clip.clear();
    pp.progress = [&](const char*, uint64_t d, uint64_t n) { progress("proxy", d, n); };
    if (p.proxy_spec == "iso" || p.proxy_spec.empty()) {
        if (Status s = buildIsoProxy(*volume, tf, pp, &proxy, &rep.proxy); !s.ok()) return s;
        proxy.metadata = proxyMetadata("iso", info, tf, pp, rep.proxy);
    } else if (p.proxy_spec == "sphere") {
        if (Status s = buildSphereProxy(*volume, tf, pp, &proxy, &rep.proxy); !s.ok()) return s;
        proxy.metadata = proxyMetadata("sphere", info, tf, pp, rep.proxy);
    } else {
        if (Status s = loadProxyFile(p.proxy_spec, &proxy); !s.ok()) return s;
        if (!pp.clip.empty())
            if (Status s = clipMesh(&proxy, pp.clip); !s.ok()) return Status::error(p.proxy_spec + ": " + s.message);
        rep.proxy.final_triangles = proxy.triangles.size();
    }
    std::string editable_metadata;
    if (p.editable) {
        const bool built = p.proxy_spec == "iso" || p.proxy_spec.empty() || p.proxy_spec == "sphere";
        editable_metadata = editableMetadata(proxy, built);
        const Mesh outer = std::move(proxy);
        if (Status s = cutOuterProxy(outer, p.proxy.clip, built, &proxy); !s.ok())
            return built ? s : Status::error(p.proxy_spec + ": " + s.message);
        rep.proxy.final_triangles = proxy.triangles.size();
    }
    // Exactly what the staged path sees: the proxy as its PLY file gives it back.
    {
        const std::string ply = encodePly(proxy);
        Mesh reread;
        if (Status s = parseMesh(reinterpret_cast<const uint8_t*>(ply.data()), ply.size(), "proxy", MeshFileFormat::Ply,
                                 &reread);
            !s.ok())
            return s;
        compactVertices(&reread);
        if (Status s = checkClosedManifold(reread, "proxy"); !s.ok()) return s;
        proxy = std::move(reread);
        stage("proxy", ply.size());
    }

    // Slices -> key views, view by view (the slices of one view live only while it is composed).
    RenderParams rp;
    rp.step = p.step;
    rp.threads = p.threads;
    std::unique_ptr<RayCaster> caster;
    if (Status s = RayCaster::create(*volume, tf, rp, &caster); !s.ok()) return s;
    const std::string slice_meta = sliceMetadata(info, tf, p.views_spec, p.slices, p.step);
    PackInput input;
    input.proxy = proxy;
    input.cameras = cameras;
    input.key_views.resize(cameras.size());
    input.keyviews_metadata = json::parse(keyviewsMetadata(slice_meta)).dump();
    input.editable_metadata = editable_metadata;
    formats::RaySliceSet kept;
    kept.metadata_json = slice_meta;
    const bool keep = !p.keep_slices_dir.empty();
    auto before_write = [&](const std::string& path) {
        if (p.before_write) p.before_write(path);
    };
    // The kept slices' run id: everything their bytes depend on (slice_progress.h).
    std::string run_id;
    if (keep) {
        json run{{"command", "bake --keep-slices"},
                 {"slices_metadata", slice_meta},
                 {"cameras", formats::camerasToJson(cameras)},
                 {"png_bits", 8},
                 {"step", caster->step()},
                 {"tf", tf.toJson()},
                 {"volume", volumeFingerprint(p.volume_path, info)}};
        run_id = sliceRunId(run.dump());
    }
    const SliceProgress record(p.keep_slices_dir, run_id);
    if (keep && !isDirectory(record.recordDir())) {
        before_write(record.recordDir());  // an empty directory: removed like a file on failure
        if (::mkdir(record.recordDir().c_str(), 0755) != 0 && !isDirectory(record.recordDir()))
            return Status::error(record.recordDir() + ": cannot create directory");
    }
    if (p.editable) input.ray_slices.resize(cameras.size());
    // Front slices (raycast.h), always: the key views' content depth comes from them, and so do
    // clipped key views (also later ones: kept slices may be cut by `proxy --clip`, editable assets
    // by recut).
    std::vector<ImageRGBA> slices, front_slices;
    std::vector<float> content_depth;
    DepthBuffer depth;
    ImageRGBA key;
    double seconds_slices = 0, seconds_keys = 0;
    uint64_t slice_bytes = 0, key_bytes = 0;
    std::vector<uint8_t> png;
    for (size_t v = 0; v < cameras.size(); ++v) {
        double a = seconds();
        const std::vector<double> depths = evenSliceDepths(info, cameras[v], p.slices);
        formats::RaySliceSetView kv;
        kv.camera = cameras[v];
        std::vector<SliceFileEntry> expected;
        for (size_t k = 0; keep && k < depths.size(); ++k) {
            char name[64];
            std::snprintf(name, sizeof name, "view_%04zu_slice_%03zu.png", v, k);
            kv.slices.push_back({depths[k], name, {}});
            expected.push_back({name, depths[k]});
        }
        // The front slices' files after all slices: check() then reads back composeKeyView's order.
        for (size_t k = 0; keep && k < depths.size(); ++k) {
            char name[64];
            std::snprintf(name, sizeof name, "view_%04zu_front_%03zu.png", v, k);
            kv.slices[k].front = name;
            expected.push_back({name, depths[k]});
        }
        std::string why;
        // A kept view that checks out is read back: its PNGs hold exactly what quantizeLikePng8
        // makes of the render, so the key view composed from them is the same.
        const bool resumed =
            p.resume && record.check(v, expected, cameras[v].width, cameras[v].height, &why, &slices);
        if (p.resume && !resumed && why != "no progress record")
            std::fprintf(stderr, "ibvr-bake: bake: kept view %zu: %s; rendering it again\n", v, why.c_str());
        if (!resumed) {
            RenderStats rs;
            if (Status s = caster->renderSlices(cameras[v], depths, &slices, &rs, &front_slices);
                !s.ok())
                return s;
            for (auto& f : front_slices) slices.push_back(std::move(f));  // [slices..., fronts...]
            front_slices.clear();
        }
        std::vector<SliceFileEntry> written;
        for (size_t k = 0; k < slices.size(); ++k) {
            const size_t count = depths.size();
            if (keep && !resumed) {
                const std::string& file = k < count ? kv.slices[k].file : kv.slices[k - count].front;
                const std::string path = p.keep_slices_dir + "/" + file;
                if (Status s = formats::encodePngRGBA(slices[k], 8, &png); !s.ok())
                    return Status::error(path + ": " + s.message);
                before_write(path);
                if (Status s = formats::writeFileAtomic(path, png.data(), png.size()); !s.ok()) return s;
                written.push_back(describeSliceFile(file, depths[k % count], png));
            }
            quantizeLikePng8(&slices[k]);
            slice_bytes += slices[k].rgba.size();  // 8-bit RGBA bytes: one per float channel
        }
        if (keep && !resumed) {
            before_write(record.recordPath(v));
            if (Status s = record.record(v, written); !s.ok()) return s;
        }
        if (keep) kept.views.push_back(std::move(kv));
        if (p.editable) {
            formats::RaySliceView& rv = input.ray_slices[v];
            for (size_t k = 0; k < slices.size(); ++k) {
                // The bytes of the slice's PNG (recut.h); front slices after the slices.
                if (k < depths.size()) {
                    rv.depths.push_back(float(depths[k]));
                    rv.rgba.push_back(raySliceBytes(slices[k]));
                } else {
                    rv.front_rgba.push_back(raySliceBytes(slices[k]));
                }
            }
        }
        double b = seconds();
        rasteriseDepth(cameras[v], proxy, &depth);
        std::vector<const ImageRGBA*> ptrs;
        for (const auto& s : slices) ptrs.push_back(&s);
        std::vector<float>* want_depth = p.content_depth ? &content_depth : nullptr;
        if (Status s = composeKeyView(depth, proxy, depths, ptrs, KeyViewParams{}, &key, want_depth); !s.ok())
            return s;
        quantizeLikePng8(&key);
        input.key_views[v] = toKeyViewImage(key, want_depth);
        key_bytes += input.key_views[v].rgba.size();
        double c = seconds();
        seconds_slices += b - a;
        seconds_keys += c - b;
        progress("slices", v + 1, cameras.size());
    }
    if (keep) {
        before_write(p.keep_slices_dir + "/views.json");
        if (Status s = formats::writeRaySliceSetJson(p.keep_slices_dir, kept); !s.ok()) return s;
    }
    rep.stages.push_back({"slices", seconds_slices, slice_bytes});
    rep.stages.push_back({"keyviews", seconds_keys, key_bytes});
    t = seconds();

    formats::AssetData asset;
    PackParams pk = p.pack;
    pk.threads = p.threads;
    pk.progress = [&](const char* s, uint64_t d, uint64_t n) { progress(s, d, n); };
    if (Status s = packAsset(input, pk, &asset, &rep.pack); !s.ok()) return s;
    rep.stages.push_back({"bsp", rep.pack.seconds_bsp, rep.pack.bsp_nodes * sizeof(formats::BspNode)});
    rep.stages.push_back({"visibility", rep.pack.seconds_visibility, asset.visibility.bits.size() * 8});
    t = seconds();
    progress("write", 0, 1);
    if (Status s = formats::writeAsset(out_path, asset, pk.zstd_level); !s.ok()) return s;
    struct stat st {};
    rep.asset_bytes = ::stat(out_path.c_str(), &st) == 0 ? uint64_t(st.st_size) : 0;
    stage("write", rep.asset_bytes);
    progress("write", 1, 1);
    return Status::success();
}

} // namespace ibvr::baker
