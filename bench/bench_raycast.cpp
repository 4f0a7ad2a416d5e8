// bench/bench_raycast.cpp: samples per second of the ray caster (truth renders and ray slices) on
// a generated 128^3 phantom (the ellipsoids of the reference make_phantom.py in $IBVR_PEERS, same TF as
// phantom_tf.txt), 256x256, the peers' default view and step. With IBVR_DATA set, the same on
// the 256^3 bonsai. The peers (teem-miter, VTK) are timed side by side by bench/compare_truth.sh.
#include <ibvr/baker/raycast.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace ibvr;

std::unique_ptr<baker::MemoryVolume> makePhantom(int n) {
    struct Ellipsoid {
        double density, c[3], r[3];
    };
    const Ellipsoid objects[] = {
        {60, {0.00, 0.00, 0.00}, {0.80, 0.60, 0.70}},    {120, {0.35, 0.10, 0.10}, {0.25, 0.25, 0.25}},
        {200, {-0.30, -0.20, 0.20}, {0.18, 0.18, 0.18}}, {250, {0.00, 0.40, -0.30}, {0.12, 0.12, 0.12}},
        {160, {-0.20, 0.25, -0.35}, {0.30, 0.10, 0.12}}, {230, {0.60, 0.45, 0.50}, {0.08, 0.08, 0.08}},
    };
    const double edge = 0.02, h = 2.0 / (n - 1);
    std::vector<float> v(size_t(n) * n * n, 0.0f);
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const double p[3] = {-1 + x * h, -1 + y * h, -1 + z * h};
                double value = 0;
                for (const Ellipsoid& e : objects) {
                    const double q =
                        std::hypot((p[0] - e.c[0]) / e.r[0], (p[1] - e.c[1]) / e.r[1], (p[2] - e.c[2]) / e.r[2]);
                    const double sd = (q - 1.0) * std::min({e.r[0], e.r[1], e.r[2]});
                    double w = std::clamp(0.5 - sd / (2 * edge), 0.0, 1.0);
                    w = w * w * (3 - 2 * w);
                    value = std::max(value, e.density * w);
                }
                v[(size_t(z) * n + y) * n + x] = float(std::rint(value));
            }
    baker::VolumeInfo info;
    info.dims = {n, n, n};
    info.spacing = {h, h, h};
    info.origin = {-1, -1, -1};
    info.value_min = 0;
    info.value_max = 255;
    info.source = "phantom";
    return std::make_unique<baker::MemoryVolume>(info, std::move(v));
}

baker::TransferFunction phantomTf() {
    baker::TransferFunction tf;
    tf.name = "phantom_tf";
    const double pts[][5] = {{0, 0, 0, 0, 0},         {30, 0.2, 0.4, 1, 0},     {60, 0.2, 0.4, 1, 0.01},
                             {90, 0.2, 0.4, 1, 0.01}, {120, 0.1, 1, 0.2, 0.06}, {150, 1, 1, 0.2, 0.06},
                             {165, 1, 1, 0.2, 0.10},  {200, 1, 0.4, 0.1, 0.15}, {230, 1, 0.1, 0.1, 0.30},
                             {255, 1, 1, 1, 0.40}};
    for (const auto& p : pts) {
        tf.color.push_back({p[0], p[1], p[2], p[3]});
        baker::TransferFunction::OpacityPoint o;
        o.x = p[0];
        o.a = p[4];
        tf.opacity.push_back(o);
    }
    tf.unit_distance = 0.01;
    return tf;
}

formats::Camera peerCamera() {
    formats::Camera c;
    c.eye[0] = 0;
    c.eye[1] = -5;
    c.eye[2] = 2;
    c.at[0] = c.at[1] = c.at[2] = 0;
    c.up[0] = 0;
    c.up[1] = 0;
    c.up[2] = 1;
    c.fov_deg = 30;
    c.width = c.height = 256;
    return c;
}

const baker::MemoryVolume& phantom() {
    static const std::unique_ptr<baker::MemoryVolume> v = makePhantom(128);
    return *v;
}

std::unique_ptr<baker::RayCaster> caster(unsigned threads) {
    baker::RenderParams p;
    p.step = 0.005;
    p.threads = threads;
    std::unique_ptr<baker::RayCaster> rc;
    if (!baker::RayCaster::create(phantom(), phantomTf(), p, &rc).ok()) std::abort();
    return rc;
}

void BM_Truth(benchmark::State& state) {
    auto rc = caster(unsigned(state.range(0)));
    uint64_t samples = 0;
    for (auto _ : state) {
        formats::ImageRGBA img;
        baker::RenderStats stats;
        if (!rc->renderTruth(peerCamera(), &img, &stats).ok()) std::abort();
        samples += stats.samples;
        benchmark::DoNotOptimize(img.rgba.data());
    }
    state.SetItemsProcessed(int64_t(samples));
    state.counters["frames/s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Truth)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Slices8(benchmark::State& state) {
    auto rc = caster(unsigned(state.range(0)));
    const formats::Camera cam = peerCamera();
    const std::vector<double> depths = baker::evenSliceDepths(phantom().info(), cam, 8);
    uint64_t samples = 0;
    for (auto _ : state) {
        std::vector<formats::ImageRGBA> out;
        baker::RenderStats stats;
        if (!rc->renderSlices(cam, depths, &out, &stats).ok()) std::abort();
        samples += stats.samples;
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(int64_t(samples));
}
BENCHMARK(BM_Slices8)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// What a bake renders per view: 20 slices and their front slices (the seed paper's count).
void BM_Slices20Fronts(benchmark::State& state) {
    auto rc = caster(unsigned(state.range(0)));
    const formats::Camera cam = peerCamera();
    const std::vector<double> depths = baker::evenSliceDepths(phantom().info(), cam, 20);
    std::vector<formats::ImageRGBA> out, fronts;  // reused view after view, as the bake does
    uint64_t samples = 0;
    for (auto _ : state) {
        baker::RenderStats stats;
        if (!rc->renderSlices(cam, depths, &out, &stats, &fronts).ok()) std::abort();
        samples += stats.samples;
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(int64_t(samples));
}
BENCHMARK(BM_Slices20Fronts)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The speed case of bench/speed_truth.sh: 256^3 bonsai (IBVR_DATA), its TF (bench/peer_cases.py
// bonsai), view from (0.3, -1, 0.4) fitting the bounding sphere into fov 30, step 0.5. `shade`: the
// same with --shade (VTK's terms), for the cost of shading per sample.
void bonsaiTruth(benchmark::State& state, bool shade) {
    const char* data = std::getenv("IBVR_DATA");
    std::unique_ptr<baker::Volume> vol;
    if (!data || !baker::loadVolume(std::string(data) + "/volumes/ct_bonsai_256x256x256_uint8.nrrd", &vol).ok()) {
        state.SkipWithError("IBVR_DATA not set or bonsai missing");
        return;
    }
    baker::TransferFunction tf;
    tf.name = "bonsai";
    const double pts[][5] = {{0, 0, 0, 0, 0},           {35, 0.2, 0.8, 0.2, 0},     {50, 0.2, 0.8, 0.2, 0.03},
                             {90, 0.3, 0.7, 0.2, 0.06}, {120, 0.6, 0.4, 0.2, 0.15}, {255, 0.9, 0.8, 0.7, 0.4}};
    for (const auto& p : pts) {
        tf.color.push_back({p[0], p[1], p[2], p[3]});
        baker::TransferFunction::OpacityPoint o;
        o.x = p[0];
        o.a = p[4];
        tf.opacity.push_back(o);
    }
    tf.unit_distance = 1.0;
    baker::RenderParams params;
    params.step = 0.5;
    params.threads = unsigned(state.range(0));
    params.shading.enabled = shade;
    std::unique_ptr<baker::RayCaster> rc;
    if (!baker::RayCaster::create(*vol, tf, params, &rc).ok()) std::abort();
    const auto lo = vol->info().boxMin(), hi = vol->info().boxMax();
    double dir[3] = {0.3, -1.0, 0.4}, r2 = 0;
    const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (int a = 0; a < 3; ++a) r2 += (hi[a] - lo[a]) * (hi[a] - lo[a]) / 4;
    const double dist = 1.05 * std::sqrt(r2) / std::sin(15.0 * 3.14159265358979323846 / 180.0);
    formats::Camera cam = peerCamera();
    for (int a = 0; a < 3; ++a) {
        cam.at[a] = (lo[a] + hi[a]) / 2;
        cam.eye[a] = cam.at[a] + dir[a] / len * dist;
    }
    uint64_t samples = 0;
    for (auto _ : state) {
        formats::ImageRGBA img;
        baker::RenderStats stats;
        if (!rc->renderTruth(cam, &img, &stats).ok()) std::abort();
        samples += stats.samples;
        benchmark::DoNotOptimize(img.rgba.data());
    }
    state.SetItemsProcessed(int64_t(samples));
}
void BM_BonsaiTruth(benchmark::State& state) { bonsaiTruth(state, false); }
void BM_BonsaiTruthShaded(benchmark::State& state) { bonsaiTruth(state, true); }
BENCHMARK(BM_BonsaiTruth)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BonsaiTruthShaded)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Prepare(benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(caster(2).get());
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(phantom().info().voxelCount()));
}
BENCHMARK(BM_Prepare)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
