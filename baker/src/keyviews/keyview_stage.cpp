// baker/src/keyviews/keyview_stage.cpp: the keyviews stage over directories (buildKeyViewDir) and
// the provenance it carries forward to pack (keyviews.h).
#include <ibvr/baker/keyviews.h>

#include "../common/metadata_json.h"

#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/file_write.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

namespace ibvr::baker {

using formats::ImageRGBA;
using nlohmann::json;

std::string keyviewsMetadata(const std::string& slices_metadata) {
    json j{{"slices", detail::parseOr(slices_metadata, json(slices_metadata))},
           {"keyviews", {{"png_bits", 8}, {"exact_outer_faces", true}, {"depth", "image-aligned, front-most"}}}};
    return j.dump();
}

Status writeKeyViewsMetadata(const std::string& dir, const std::string& slices_metadata) {
    const std::string text = keyviewsMetadata(slices_metadata) + "\n";
    return formats::writeFileAtomic(dir + "/" + formats::kKeyViewsMetadataFile, text.data(), text.size());
}

namespace {

// A file of the slice set in `dir`, by its views.json name.
std::string sliceSetPath(const std::string& dir, const std::string& file) {
    return dir + (!dir.empty() && dir.back() != '/' ? "/" : "") + file;
}

// formats::readSliceImage's checks and messages, reading PNG samples instead of float.
Status readSlice(const std::string& dir, const formats::RaySliceSet& set, size_t view, size_t slice,
                 formats::PngSamples* out) {
    const formats::RaySliceSetView& v = set.views[view];
    const bool front = slice >= v.slices.size();  // front slice slice - K (slicesUsed with fronts)
    const size_t k = front ? slice - v.slices.size() : slice;
    const std::string& file = front ? v.slices[k].front : v.slices[k].file;
    const std::string field =
        "views[" + std::to_string(view) + "].slices[" + std::to_string(k) + "]." + (front ? "front" : "file");
    if (!formats::isSafeRelativePngName(file))
        return Status::error(sliceSetPath(dir, "views.json") + ": field '" + field +
                             "': not a safe relative .png name");
    const std::string path = sliceSetPath(dir, file);
    if (Status s = formats::readPngSamples(path, out); !s.ok()) return s;
    if (out->width != v.camera.width || out->height != v.camera.height)
        return Status::error(path + ": image is " + std::to_string(out->width) + "x" + std::to_string(out->height) +
                             ", but its view's camera (" + field + ") is " + std::to_string(v.camera.width) + "x" +
                             std::to_string(v.camera.height));
    return Status::success();
}

}  // namespace

Status buildKeyViewDir(const std::string& slice_dir, const Mesh& proxy, const std::string& out_dir, unsigned threads,
                       const KeyViewParams& params, const std::function<void(uint64_t, uint64_t)>& progress,
                       KeyViewStageStats* stats) {
    using clock = std::chrono::steady_clock;
    formats::RaySliceSet set;
    if (Status s = formats::readRaySliceSet(slice_dir, &set); !s.ok()) return s;
    const size_t views = set.views.size();
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = unsigned(std::min<size_t>(threads, std::max<size_t>(views, 1)));
    std::vector<Status> errors(views);
    std::vector<std::string> files(views);
    std::atomic<size_t> next{0}, done{0};
    std::atomic<bool> failed{false};
    std::mutex stats_mutex, progress_mutex;
    KeyViewStageStats total;
    // Each view: raster first, then read only the slices the proxy's depths bracket (slicesUsed; an
    // outer face needs only the slice in front of it), as PNG samples converted per used pixel.
    // Buffers are per thread and reused from view to view.
    auto worker = [&] {
        KeyViewStageStats local;
        std::vector<formats::PngSamples> slices;
        std::vector<const formats::PngSamples*> ptrs;
        std::vector<double> depths;
        DepthBuffer depth;
        ImageRGBA key;
        std::vector<float> content_depth, box;
        for (;;) {
            const size_t v = next.fetch_add(1);
            if (v >= views || failed.load()) break;
            const auto& view = set.views[v];
            const size_t count = view.slices.size();
            auto t0 = clock::now();
            rasteriseDepth(view.camera, proxy, &depth);
            depths.resize(count);
            for (size_t k = 0; k < count; ++k) depths[k] = view.slices[k].depth;
            const bool fronts = count > 0 && !view.slices[0].front.empty();
            // The slice set's box content depth, when it has one, spares reading the front slices
            // behind outer faces (keyviews.h); without it, it is computed from them.
            const bool box_given = fronts && params.content_depth && !view.content_depth.empty();
            const std::vector<bool> used = slicesUsed(depth, proxy, depths, params, fronts, box_given);
            auto t1 = clock::now();
            slices.resize(std::max(slices.size(), used.size()));
            ptrs.assign(used.size(), nullptr);
            Status s;
            if (box_given) {
                if (!formats::isSafeRelativePngName(view.content_depth))
                    s = Status::error(sliceSetPath(slice_dir, "views.json") + ": field 'views[" + std::to_string(v) +
                                      "].content_depth': not a safe relative .png name");
                else
                    s = formats::readDepthPng(sliceSetPath(slice_dir, view.content_depth), view.camera.width,
                                              view.camera.height, &box);
            }
            for (size_t k = 0; k < used.size() && s.ok(); ++k) {
                if (!used[k]) {
                    ++local.slices_skipped;
                    continue;
                }
                s = readSlice(slice_dir, set, v, k, &slices[k]);
                ptrs[k] = &slices[k];
                ++local.slices_read;
            }
            auto t2 = clock::now();
            if (s.ok())
                s = composeKeyViewSamples(depth, proxy, depths, ptrs, params, &key,
                                          params.content_depth ? &content_depth : nullptr, box_given ? &box : nullptr);
            auto t3 = clock::now();
            const std::string name = formats::viewFileName(v);
            files[v] = name;
            // Fast zlib: pack decodes the key views and stores them with its own filter + zstd. Not
            // synced one by one: syncFileSystem below, before views.json, makes them all durable.
            if (s.ok()) s = formats::writePngRGBA(out_dir + "/" + name, key, 8, formats::kPngFast, false);
            if (s.ok() && fronts && params.content_depth) {
                // The content depth for pack (pack.h); written with fronts only, so every view or none.
                s = formats::writeDepthPng(out_dir + "/" + formats::keyViewDepthFileName(v), depth.width, depth.height,
                                           content_depth, false);
            }
            auto t4 = clock::now();
            local.seconds_read += std::chrono::duration<double>(t2 - t1).count();
            local.seconds_compose += std::chrono::duration<double>((t1 - t0) + (t3 - t2)).count();
            local.seconds_write += std::chrono::duration<double>(t4 - t3).count();
            if (!s.ok()) {
                errors[v] = s;
                failed.store(true);
                break;
            }
            const size_t d = done.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(d, views);
            }
        }
        std::lock_guard<std::mutex> lock(stats_mutex);
        total.slices_read += local.slices_read;
        total.slices_skipped += local.slices_skipped;
        total.seconds_read += local.seconds_read;
        total.seconds_compose += local.seconds_compose;
        total.seconds_write += local.seconds_write;
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    // Report the error of the lowest view index, so the message does not depend on thread timing.
    for (const Status& e : errors)
        if (!e.ok()) return e;
    std::vector<formats::Camera> cameras;
    cameras.reserve(views);
    for (const auto& v : set.views) cameras.push_back(v.camera);
    // keyviews.json carries the slice set's provenance to `pack`; views.json comes last, so a
    // directory with a views.json is complete (also after a power loss: the key views are synced).
    if (Status s = formats::syncFileSystem(out_dir); !s.ok()) return s;
    if (Status s = writeKeyViewsMetadata(out_dir, set.metadata_json); !s.ok()) return s;
    if (Status s = formats::writeViewSetJson(out_dir, cameras, files); !s.ok()) return s;
    total.views = uint32_t(views);
    if (stats) *stats = total;
    return Status::success();
}

}  // namespace ibvr::baker
