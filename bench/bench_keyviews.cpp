// bench/bench_keyviews.cpp: the keyviews stage (issue 4's target: 600 views x 20 slices at 256^2 in
// <= 5 s on 2 cores, PNG decoding included).
//   BM_KeyViewsStage/T     buildKeyViewDir on T threads over the slice directory on disk: the whole
//                          `ibvr-bake keyviews` (raster, PNG decode of the slices used, compose,
//                          PNG encode + write of the key views, views.json).
//   BM_KeyViewsStageAllSlices/T  the same work structured as the stage was before slicesUsed: every
//                          slice decoded to float (readSliceImage, with today's decoder),
//                          composeKeyView, key views written at zlib 6 with adaptive filters.
//   BM_KeyViewsKernel/T    the in-memory kernel for all views on T threads (no I/O, no PNG):
//                          rasteriseDepth + composeKeyView from float slices held in memory.
//   BM_SliceDecodeFloat    readPngRGBA of one slice (PNG -> premultiplied float).
//   BM_SliceDecodeSamples  readPngSamples of one slice (PNG -> samples, the stage's decode).
//   BM_KeyViewEncode/L     one key view to PNG bytes at zlib level L (6: kPngSmall, 1: kPngFast).
// The slice set is rendered once per process into $TMPDIR (not timed) by the ray caster from
// $IBVR_DATA/volumes/ct_head_headsq_64x64x93_int16.nrrd with ct-bone (the synthetic demo phantom
// when that is missing), with an iso proxy of 10 000 faces, views sphere:N, as `ibvr-bake slices`
// writes them (8-bit PNG unless IBVR_BENCH_BITS=16). IBVR_BENCH_VIEWS (600), IBVR_BENCH_SLICES (20)
// and IBVR_BENCH_SIZE (256) size it; the kernel holds IBVR_BENCH_KERNEL_VIEWS (60) views in memory
// and cycles over them (the float slices of 600 views would need 6 GB). IBVR_BENCH_SLICE_DIR (with
// IBVR_BENCH_PROXY, a PLY) runs on an existing slice set instead of rendering one.
#include <ibvr/baker/bake.h>
#include <ibvr/baker/demo_volume.h>
#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/view_set.h>

#include <benchmark/benchmark.h>

#include <unistd.h>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

int envInt(const char* name, int fallback) {
    const char* v = std::getenv(name);
    return v && *v ? std::atoi(v) : fallback;
}

[[noreturn]] void die(const std::string& what) {
    std::fprintf(stderr, "bench_keyviews: %s\n", what.c_str());
    std::exit(1);
}

struct Fixture {
    std::string dir, source;
    Mesh proxy;
    formats::RaySliceSet set;
    int views = 0, slices = 0, bits = 8;
    std::vector<std::vector<formats::ImageRGBA>> memory;  // the kernel's views, float slices
    uint64_t slice_file_bytes = 0;

    Fixture() {
        views = envInt("IBVR_BENCH_VIEWS", 600);
        slices = envInt("IBVR_BENCH_SLICES", 20);
        bits = envInt("IBVR_BENCH_BITS", 8);
        const int size = envInt("IBVR_BENCH_SIZE", 256);
        const int kernel_views = std::min(views, envInt("IBVR_BENCH_KERNEL_VIEWS", 60));
        dir = (std::filesystem::temp_directory_path() / ("ibvr_bench_keyviews_" + std::to_string(::getpid()))).string();
        std::filesystem::create_directories(dir + "/slices");
        if (const char* given = std::getenv("IBVR_BENCH_SLICE_DIR"); given && *given) {
            useGiven(given, kernel_views);
            return;
        }

        std::unique_ptr<Volume> volume;
        const char* data = std::getenv("IBVR_DATA");
        source =
            std::string(data && *data ? data : "/work/shared/data") + "/volumes/ct_head_headsq_64x64x93_int16.nrrd";
        if (!std::filesystem::exists(source) || !loadVolume(source, &volume).ok()) {
            source = "demo phantom 64^3";
            if (Status s = makeDemoVolume(64, &volume); !s.ok()) die(s.message);
        }
        const VolumeInfo& info = volume->info();
        TransferFunction tf;
        if (Status s = loadTransferFunction("ct-bone", info, &tf); !s.ok()) die(s.message);
        ProxyParams pp;
        ProxyReport report;
        if (Status s = buildIsoProxy(*volume, tf, pp, &proxy, &report); !s.ok()) die(s.message);
        formats::ViewSetParams vsp;
        vsp.width = vsp.height = uint32_t(size);
        std::vector<formats::Camera> cameras;
        if (Status s = formats::makeViewSet("sphere:" + std::to_string(views), info.viewBox(), vsp, &cameras); !s.ok())
            die(s.message);
        std::unique_ptr<RayCaster> caster;
        if (Status s = RayCaster::create(*volume, tf, RenderParams{}, &caster); !s.ok()) die(s.message);
        std::vector<formats::ImageRGBA> imgs;
        for (size_t v = 0; v < cameras.size(); ++v) {
            const std::vector<double> depths = evenSliceDepths(info, cameras[v], slices);
            RenderStats rs;
            if (Status s = caster->renderSlices(cameras[v], depths, &imgs, &rs); !s.ok()) die(s.message);
            formats::RaySliceSetView view;
            view.camera = cameras[v];
            for (size_t k = 0; k < imgs.size(); ++k) {
                char name[64];
                std::snprintf(name, sizeof name, "view_%04zu_slice_%03zu.png", v, k);
                const std::string path = dir + "/slices/" + name;
                if (Status s = formats::writePngRGBA(path, imgs[k], bits); !s.ok()) die(s.message);
                slice_file_bytes += std::filesystem::file_size(path);
                view.slices.push_back({depths[k], name});
                // The kernel sees what the stage decodes: the PNG's values, not the render's.
                if (int(v) < kernel_views)
                    if (Status s = formats::readPngRGBA(path, &imgs[k]); !s.ok()) die(s.message);
            }
            if (int(v) < kernel_views) memory.push_back(imgs);
            set.views.push_back(std::move(view));
        }
        if (Status s = formats::writeRaySliceSetJson(dir + "/slices", set); !s.ok()) die(s.message);
        std::fprintf(stderr,
                     "bench_keyviews: %d views x %d slices at %dx%d, %d-bit PNG (%.1f MB) from %s, proxy %zu faces\n",
                     views, slices, size, size, bits, slice_file_bytes / 1e6, source.c_str(), proxy.triangles.size());
    }
    ~Fixture() { std::filesystem::remove_all(dir); }

    // An existing slice set (e.g. `ibvr-bake slices`) and IBVR_BENCH_PROXY (a PLY): linked, not copied.
    void useGiven(const std::string& given, int kernel_views) {
        std::filesystem::remove(dir + "/slices");
        std::filesystem::create_directory_symlink(std::filesystem::absolute(given), dir + "/slices");
        const char* proxy_path = std::getenv("IBVR_BENCH_PROXY");
        if (!proxy_path || !*proxy_path) die("IBVR_BENCH_SLICE_DIR needs IBVR_BENCH_PROXY");
        if (Status s = loadProxyFile(proxy_path, &proxy); !s.ok()) die(s.message);
        if (Status s = formats::readRaySliceSet(given, &set); !s.ok()) die(s.message);
        views = int(set.views.size());
        slices = set.views.empty() ? 0 : int(set.views[0].slices.size());
        for (int v = 0; v < std::min(views, kernel_views); ++v) {
            std::vector<formats::ImageRGBA> imgs(set.views[size_t(v)].slices.size());
            for (size_t k = 0; k < imgs.size(); ++k)
                if (Status s = formats::readSliceImage(given, set, size_t(v), k, &imgs[k]); !s.ok()) die(s.message);
            memory.push_back(std::move(imgs));
        }
        formats::PngSamples first;
        if (views && slices && formats::readPngSamples(dir + "/slices/" + set.views[0].slices[0].file, &first).ok())
            bits = first.bits;
        source = given;
        std::fprintf(stderr, "bench_keyviews: %d views x %d slices, %d-bit PNG, from %s, proxy %s (%zu faces)\n", views,
                     slices, bits, given.c_str(), proxy_path, proxy.triangles.size());
    }

    std::string outDir(const char* name) const {
        const std::string out = dir + "/" + name;
        std::filesystem::remove_all(out);
        std::filesystem::create_directories(out);
        return out;
    }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

void counters(benchmark::State& state, const Fixture& f) {
    state.SetItemsProcessed(state.iterations() * f.views);
    state.counters["views"] = f.views;
    state.counters["slices"] = f.slices;
    state.counters["bits"] = f.bits;
}

void BM_KeyViewsStage(benchmark::State& state) {
    Fixture& f = fixture();
    const std::string out = f.outDir("keys");
    KeyViewStageStats st;
    for (auto _ : state) {
        Status s = buildKeyViewDir(f.dir + "/slices", f.proxy, out, unsigned(state.range(0)), KeyViewParams{}, {}, &st);
        if (!s.ok()) state.SkipWithError(s.message.c_str());
    }
    counters(state, f);
    state.counters["slices_read"] = double(st.slices_read);
    state.counters["slices_skipped"] = double(st.slices_skipped);
}

// The stage as it was before slicesUsed / PNG samples / fast zlib (same outputs, see the header).
void BM_KeyViewsStageAllSlices(benchmark::State& state) {
    Fixture& f = fixture();
    const std::string slice_dir = f.dir + "/slices", out = f.outDir("keys_all");
    const unsigned threads = unsigned(state.range(0));
    for (auto _ : state) {
        std::atomic<size_t> next{0};
        std::atomic<bool> failed{false};
        auto worker = [&] {
            std::vector<formats::ImageRGBA> imgs;
            DepthBuffer depth;
            formats::ImageRGBA key;
            for (size_t v; (v = next.fetch_add(1)) < f.set.views.size() && !failed.load();) {
                const auto& view = f.set.views[v];
                imgs.resize(view.slices.size());
                std::vector<double> depths;
                std::vector<const formats::ImageRGBA*> ptrs;
                bool ok = true;
                for (size_t k = 0; k < view.slices.size() && ok; ++k) {
                    ok = formats::readSliceImage(slice_dir, f.set, v, k, &imgs[k]).ok();
                    depths.push_back(view.slices[k].depth);
                    ptrs.push_back(&imgs[k]);
                }
                rasteriseDepth(view.camera, f.proxy, &depth);
                ok = ok && composeKeyView(depth, f.proxy, depths, ptrs, KeyViewParams{}, &key).ok();
                char name[32];
                std::snprintf(name, sizeof name, "/view_%04zu.png", v);
                ok = ok && formats::writePngRGBA(out + name, key, 8, formats::kPngSmall).ok();
                if (!ok) failed.store(true);
            }
        };
        std::vector<std::thread> pool;
        for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
        worker();
        for (auto& t : pool) t.join();
        if (failed.load()) state.SkipWithError("reading or writing failed");
    }
    counters(state, f);
}

// All views (cycling over the ones held in memory), T threads, no I/O.
void BM_KeyViewsKernel(benchmark::State& state) {
    Fixture& f = fixture();
    const unsigned threads = unsigned(state.range(0));
    for (auto _ : state) {
        std::atomic<size_t> next{0};
        auto worker = [&] {
            DepthBuffer depth;
            formats::ImageRGBA key;
            std::vector<double> depths;
            std::vector<const formats::ImageRGBA*> ptrs;
            for (size_t v; (v = next.fetch_add(1)) < f.set.views.size();) {
                const auto& imgs = f.memory[v % f.memory.size()];
                const auto& held = f.set.views[v % f.memory.size()];
                depths.clear();
                ptrs.clear();
                for (size_t k = 0; k < imgs.size(); ++k) {
                    depths.push_back(held.slices[k].depth);
                    ptrs.push_back(&imgs[k]);
                }
                rasteriseDepth(held.camera, f.proxy, &depth);
                if (!composeKeyView(depth, f.proxy, depths, ptrs, KeyViewParams{}, &key).ok()) std::abort();
                benchmark::DoNotOptimize(key.rgba.data());
            }
        };
        std::vector<std::thread> pool;
        for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
        worker();
        for (auto& t : pool) t.join();
    }
    counters(state, f);
}

const std::string& slicePath(const Fixture& f, size_t i) {
    static thread_local std::string path;
    const auto& view = f.set.views[(i / 7) % f.set.views.size()];
    path = f.dir + "/slices/" + view.slices[i % view.slices.size()].file;
    return path;
}

void BM_SliceDecodeFloat(benchmark::State& state) {
    Fixture& f = fixture();
    formats::ImageRGBA img;
    size_t i = 0;
    for (auto _ : state)
        if (!formats::readPngRGBA(slicePath(f, i++), &img).ok()) state.SkipWithError("decode failed");
    state.SetItemsProcessed(state.iterations());
}

void BM_SliceDecodeSamples(benchmark::State& state) {
    Fixture& f = fixture();
    formats::PngSamples img;
    size_t i = 0;
    for (auto _ : state)
        if (!formats::readPngSamples(slicePath(f, i++), &img).ok()) state.SkipWithError("decode failed");
    state.SetItemsProcessed(state.iterations());
}

void BM_KeyViewEncode(benchmark::State& state) {
    Fixture& f = fixture();
    const auto& view = f.set.views[0];
    std::vector<double> depths;
    std::vector<const formats::ImageRGBA*> ptrs;
    for (size_t k = 0; k < f.memory[0].size(); ++k) {
        depths.push_back(view.slices[k].depth);
        ptrs.push_back(&f.memory[0][k]);
    }
    DepthBuffer depth;
    formats::ImageRGBA key;
    rasteriseDepth(view.camera, f.proxy, &depth);
    if (!composeKeyView(depth, f.proxy, depths, ptrs, KeyViewParams{}, &key).ok()) std::abort();
    std::vector<uint8_t> bytes;
    for (auto _ : state)
        if (!formats::encodePngRGBA(key, 8, &bytes, int(state.range(0))).ok()) state.SkipWithError("encode failed");
    state.counters["bytes"] = double(bytes.size());
    state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK(BM_KeyViewsStage)->Arg(2)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_KeyViewsStageAllSlices)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_KeyViewsKernel)->Arg(2)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SliceDecodeFloat)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SliceDecodeSamples)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KeyViewEncode)->Arg(6)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
