// bench/bench_keyviews.cpp: the keyviews stage (issue 4's target: 600 views x 20 slices at 256^2 in
// <= 5 s on 2 cores, PNG decoding included).
//   BM_KeyViewsWithIo     buildKeyViewDir over a slice directory on disk: PNG decode + raster +
//                         compose + PNG encode/write of the key views (the whole `ibvr-bake keyviews`).
//   BM_KeyViewsCompute    raster + compose from slices already in memory (no I/O, no PNG).
//   BM_SliceDecode        readPngRGBA of one slice (what dominates the I/O variant).
// The slice set is synthetic but PNG-realistic (smooth discs with texture, alpha falling with depth)
// and is written once per process to $TMPDIR. IBVR_BENCH_VIEWS (default 600) and
// IBVR_BENCH_SLICES (default 20) size it.
#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/proxy.h>

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>
#include <unistd.h>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

int envInt(const char* name, int fallback) {
    const char* v = std::getenv(name);
    return v && *v ? std::atoi(v) : fallback;
}

struct Fixture {
    std::string dir, out;
    Mesh proxy;
    formats::RaySliceSet set;
    int views = 0, slices = 0;
    std::vector<std::vector<formats::ImageRGBA>> memory;  // first 16 views, for the compute variant

    Fixture() {
        views = envInt("IBVR_BENCH_VIEWS", 600);
        slices = envInt("IBVR_BENCH_SLICES", 20);
        dir = (std::filesystem::temp_directory_path() / ("ibvr_bench_keyviews_" + std::to_string(::getpid()))).string();
        out = dir + "/out";
        std::filesystem::create_directories(out);
        proxy = makeIcosphere({0, 0, 0}, 0.9, 10000);
        const double pi = 3.14159265358979323846;
        for (int v = 0; v < views; ++v) {
            // A spiral of cameras over the sphere at distance 4.
            double zc = 1.0 - 2.0 * (v + 0.5) / views, r = std::sqrt(1 - zc * zc), phi = v * pi * (3 - std::sqrt(5.0));
            formats::RaySliceSetView view;
            view.camera.eye[0] = 4 * r * std::cos(phi);
            view.camera.eye[1] = 4 * r * std::sin(phi);
            view.camera.eye[2] = 4 * zc;
            view.camera.at[0] = view.camera.at[1] = view.camera.at[2] = 0;
            view.camera.up[0] = 0; view.camera.up[1] = 0; view.camera.up[2] = 1;
            if (std::abs(zc) > 0.99) { view.camera.up[1] = 1; view.camera.up[2] = 0; }
            view.camera.fov_deg = 30;
            view.camera.width = view.camera.height = 256;
            std::vector<formats::ImageRGBA> imgs;
            for (int k = 0; k < slices; ++k) {
                formats::ImageRGBA img;
                img.width = img.height = 256;
                img.rgba.resize(256 * 256 * 4);
                const float fade = 1.0f - float(k) / float(slices);
                for (int y = 0; y < 256; ++y)
                    for (int x = 0; x < 256; ++x) {
                        float dx = (x - 127.5f) / 128, dy = (y - 127.5f) / 128, d2 = dx * dx + dy * dy;
                        float a = d2 < 0.5f ? fade * (0.6f + 0.3f * std::sin(9 * dx + v) * std::cos(7 * dy + k)) : 0;
                        float* p = &img.rgba[size_t(y * 256 + x) * 4];
                        p[0] = a * (0.8f + 0.2f * dx);
                        p[1] = a * 0.6f;
                        p[2] = a * (0.5f + 0.3f * dy);
                        p[3] = a;
                    }
                char name[64];
                std::snprintf(name, sizeof name, "v%04d_s%02d.png", v, k);
                formats::writePngRGBA(dir + "/" + name, img, 8);
                view.slices.push_back({2.5 + 3.0 * k / slices, name});
                if (v < 16) imgs.push_back(std::move(img));
            }
            if (v < 16) memory.push_back(std::move(imgs));
            set.views.push_back(std::move(view));
        }
        formats::writeRaySliceSetJson(dir, set);
    }
    ~Fixture() { std::filesystem::remove_all(dir); }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

void BM_KeyViewsWithIo(benchmark::State& state) {
    Fixture& f = fixture();
    for (auto _ : state) {
        Status s = buildKeyViewDir(f.dir, f.proxy, f.out, unsigned(state.range(0)), KeyViewParams{}, {}, nullptr);
        if (!s.ok()) state.SkipWithError(s.message.c_str());
    }
    state.SetItemsProcessed(state.iterations() * f.views);
    state.counters["views"] = f.views;
    state.counters["slices"] = f.slices;
}

void BM_KeyViewsCompute(benchmark::State& state) {
    Fixture& f = fixture();
    DepthBuffer buf;
    formats::ImageRGBA key;
    size_t v = 0;
    for (auto _ : state) {
        const auto& view = f.set.views[v % f.memory.size()];
        const auto& imgs = f.memory[v % f.memory.size()];
        std::vector<double> depths;
        std::vector<const formats::ImageRGBA*> ptrs;
        for (size_t k = 0; k < imgs.size(); ++k) {
            depths.push_back(view.slices[k].depth);
            ptrs.push_back(&imgs[k]);
        }
        rasteriseDepth(view.camera, f.proxy, &buf);
        composeKeyView(buf, f.proxy, depths, ptrs, KeyViewParams{}, &key);
        benchmark::DoNotOptimize(key.rgba.data());
        ++v;
    }
    state.SetItemsProcessed(state.iterations());
}

void BM_SliceDecode(benchmark::State& state) {
    Fixture& f = fixture();
    formats::ImageRGBA img;
    size_t i = 0;
    for (auto _ : state) {
        const auto& view = f.set.views[i % f.set.views.size()];
        formats::readPngRGBA(f.dir + "/" + view.slices[i % view.slices.size()].file, &img);
        ++i;
    }
    state.SetItemsProcessed(state.iterations());
}

} // namespace

BENCHMARK(BM_KeyViewsWithIo)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_KeyViewsCompute)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SliceDecode)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
