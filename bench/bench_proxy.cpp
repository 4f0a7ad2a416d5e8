// bench/bench_proxy.cpp: proxy construction: marching cubes alone and the whole iso proxy (wrap,
// simplify, containment check), on a generated 96^3 two-ball volume and, with IBVR_DATA set, on the
// shared 256-voxel volumes (CT chest, bonsai, aneurism) with the bake's default TF; plus the BSP and visibility of a
// 10k-triangle proxy.
#include <ibvr/baker/bake.h>
#include <ibvr/baker/bsp.h>
#include <ibvr/baker/proxy.h>
#include <ibvr/baker/visibility.h>

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>

using namespace ibvr;
using namespace ibvr::baker;

namespace {

std::unique_ptr<Volume> twoBalls(int n) {
    VolumeInfo info;
    info.dims = {n, n, n};
    const double s = 2.0 / (n - 1);
    info.spacing = {s, s, s};
    info.origin = {-1, -1, -1};
    info.source = "two-balls";
    std::vector<float> v(size_t(n) * n * n);
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                double px = -1 + x * s, py = -1 + y * s, pz = -1 + z * s;
                double a = 1 - std::sqrt(px * px + py * py + pz * pz) / 0.7;
                double b = 1 - std::sqrt((px - 0.5) * (px - 0.5) + py * py + pz * pz) / 0.4;
                v[(size_t(z) * n + y) * n + x] =
                    float(100 * std::max(a, b) + 5 * std::sin(20 * px) * std::sin(17 * py));
            }
    info.value_min = -300;
    info.value_max = 100;
    return std::make_unique<MemoryVolume>(info, std::move(v));
}

TransferFunction stepTf() {
    TransferFunction tf;
    tf.name = "bench";
    tf.color = {{-1000, 1, 1, 1}, {1000, 1, 1, 1}};
    tf.opacity = {{-1000, 0}, {10, 0}, {20, 0.5}, {1000, 0.5}};
    tf.unit_distance = 0.02;
    return tf;
}

void BM_MarchingCubes(benchmark::State& state) {
    auto vol = twoBalls(int(state.range(0)));
    Mesh m;
    for (auto _ : state) {
        marchingCubes(*vol, 15.0, &m);
        benchmark::DoNotOptimize(m.triangles.data());
    }
    state.SetItemsProcessed(state.iterations() * int64_t(vol->info().voxelCount()));
    state.counters["triangles"] = double(m.triangles.size());
}

void BM_IsoProxy(benchmark::State& state) {
    auto vol = twoBalls(int(state.range(0)));
    TransferFunction tf = stepTf();
    ProxyParams p;
    p.faces = 10000;
    Mesh m;
    ProxyReport r;
    for (auto _ : state) {
        Status s = buildIsoProxy(*vol, tf, p, &m, &r);
        if (!s.ok()) state.SkipWithError(s.message.c_str());
    }
    state.counters["wrap_triangles"] = double(r.wrap_triangles);
    state.counters["s_wrap"] = r.seconds_wrap;
    state.counters["s_simplify"] = r.seconds_simplify;
}

// The bake's default proxy (no --tf: its default transfer function) of a shared volume; range(0)
// picks it. What the "proxy stage" target measures: classification, contour, wrap,
// simplification and the containment check, with the bake's default thread count (all cores).
const char* const kSharedProxyVolumes[] = {"ct_chest_lidc2_256x256x133_uint8.nrrd", "ct_bonsai_256x256x256_uint8.nrrd",
                                           "angio_aneurism_256x256x256_uint8.nrrd"};

void BM_IsoProxyShared(benchmark::State& state) {
    const char* root = std::getenv("IBVR_DATA");
    if (!root) {
        state.SkipWithError("IBVR_DATA not set");
        return;
    }
    const std::string name = kSharedProxyVolumes[state.range(0)];
    state.SetLabel(name);
    std::unique_ptr<Volume> vol;
    if (!loadVolume(std::string(root) + "/volumes/" + name, &vol).ok()) {
        state.SkipWithError(("cannot load " + name).c_str());
        return;
    }
    TransferFunction tf;
    loadTransferFunction(defaultTransferFunction(vol->info()), vol->info(), &tf);
    ProxyParams p;
    Mesh m;
    ProxyReport r;
    for (auto _ : state) {
        Status s = buildIsoProxy(*vol, tf, p, &m, &r);
        if (!s.ok()) state.SkipWithError(s.message.c_str());
    }
    state.counters["coarse_block"] = double(r.coarse_block[0]);
    state.counters["mc_triangles"] = double(r.mc_triangles);
    state.counters["wrap_triangles"] = double(r.wrap_triangles);
    state.counters["attempts"] = r.attempts;
    state.counters["s_mc"] = r.seconds_mc;
    state.counters["s_wrap"] = r.seconds_wrap;
    state.counters["s_simplify"] = r.seconds_simplify;
    state.counters["s_check"] = r.seconds_check;
}

void BM_BspAndVisibility(benchmark::State& state) {
    Mesh m = makeIcosphere({0, 0, 0}, 1.0, 20480);
    // Dent it so the BSP has real work (a convex mesh never splits).
    for (auto& p : m.positions) {
        double k = 1.0 + 0.15 * std::sin(5 * p[0]) * std::sin(4 * p[1]);
        for (double& c : p) c *= k;
    }
    std::vector<formats::Camera> cams;
    for (int i = 0; i < 64; ++i) {
        formats::Camera c;
        c.eye[0] = 4 * std::cos(i * 0.1);
        c.eye[1] = 4 * std::sin(i * 0.1);
        c.eye[2] = 1;
        c.at[0] = c.at[1] = c.at[2] = 0;
        c.up[0] = 0;
        c.up[1] = 0;
        c.up[2] = 1;
        cams.push_back(c);
    }
    for (auto _ : state) {
        BspTree tree;
        buildBsp(m, BspParams{}, &tree);
        auto vis = computeVisibility(m, tree.mesh, cams, VisibilityParams{});
        benchmark::DoNotOptimize(vis.bits.data());
        state.counters["bsp_triangles"] = double(tree.mesh.triangles.size());
    }
}

}  // namespace

BENCHMARK(BM_MarchingCubes)->Arg(96)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IsoProxy)->Arg(96)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_IsoProxyShared)->DenseRange(0, 2)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_BspAndVisibility)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_MAIN();
