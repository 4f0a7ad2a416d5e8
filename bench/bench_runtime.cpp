// bench/bench_runtime.cpp: the runtime's speed through EGL (llvmpipe where there is no GPU):
// opening an asset, decoding key views, open -> first frame (slots allocated as needed, or all at create), the steady
// frame at 512^2 and 1024^2 (bilinear and bicubic lookups), the fill of a key view's empty depth texels before upload
// (per streamed view with depth planes), and the reference 3D-texture ray caster (raycast_gl.h) on the same GL device
// for volumes from 64^3 to 512^3, so that the light field's flat frame time can be read against ray casting's growth.
//
// The light field is synthetic until baked assets are at hand: a UV-sphere proxy of exactly 10 000
// triangles (radius 1), 540 key views from rings:6:4 (6 rings 4 degrees apart, 90 views each, as in
// the paper), 256^2 each, procedurally shaded semi-transparent RGBA, per-vertex visibility from the
// sphere's normals, and a BSP chain (valid for a convex proxy: every other face lies behind each
// face's plane). Set IBVR_BENCH_ASSET=FILE.olf to time a real asset instead, and
// IBVR_BENCH_WRITE_ASSET=FILE.olf to save the synthetic one (e.g. for ibvr-render --repeat).
#include <headless_egl.h>
#include "../runtime/src/depth_fill.h"
#include "raycast_gl.h"

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>
#include <ibvr/ibvr.h>

#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <vector>

namespace {

using ibvr::formats::AssetData;
using ibvr::formats::Camera;

constexpr double kPi = 3.14159265358979323846;

Camera lookAt(const double eye[3], uint32_t size, double fov = 30) {
    Camera c;
    for (int i = 0; i < 3; ++i) {
        c.eye[i] = eye[i];
        c.at[i] = 0;
    }
    c.up[0] = 0, c.up[1] = 0, c.up[2] = 1;
    c.fov_deg = fov;
    c.width = c.height = size;
    return c;
}

// Eye on the sphere of radius d at latitude lat, azimuth az (degrees); poles on z.
void orbit(double lat, double az, double d, double out[3]) {
    const double la = lat * kPi / 180, a = az * kPi / 180;
    out[0] = d * std::cos(la) * std::cos(a);
    out[1] = d * std::cos(la) * std::sin(a);
    out[2] = d * std::sin(la);
}

AssetData makeSyntheticAsset() {
    AssetData a;
    a.metadata_json = R"({"generator":"bench_runtime synthetic","volume":{"box_min":[-1,-1,-1],"box_max":[1,1,1]}})";
    // UV sphere: 100 slices, 51 rings of vertices between the poles: 2 * 100 * 50 = 10000 triangles.
    const int slices = 100, stacks = 51;
    auto& pos = a.proxy.positions;
    pos.insert(pos.end(), {0, 0, 1});
    for (int s = 1; s < stacks; ++s)
        for (int k = 0; k < slices; ++k) {
            const double th = kPi * s / stacks, ph = 2 * kPi * k / slices;
            pos.insert(pos.end(),
                       {float(std::sin(th) * std::cos(ph)), float(std::sin(th) * std::sin(ph)), float(std::cos(th))});
        }
    pos.insert(pos.end(), {0, 0, -1});
    const uint32_t south = uint32_t(pos.size() / 3 - 1);
    auto ring = [&](int s, int k) { return uint32_t(1 + (s - 1) * slices + (k % slices)); };
    auto& idx = a.proxy.indices;
    for (int k = 0; k < slices; ++k) idx.insert(idx.end(), {0, ring(1, k), ring(1, k + 1)});
    for (int s = 1; s < stacks - 1; ++s)
        for (int k = 0; k < slices; ++k) {
            idx.insert(idx.end(), {ring(s, k), ring(s + 1, k), ring(s + 1, k + 1)});
            idx.insert(idx.end(), {ring(s, k), ring(s + 1, k + 1), ring(s, k + 1)});
        }
    for (int k = 0; k < slices; ++k) idx.insert(idx.end(), {ring(stacks - 1, k), south, ring(stacks - 1, k + 1)});
    const uint32_t nt = a.proxy.triangleCount();
    for (uint32_t t = 0; t < nt; ++t) {
        const float* p0 = &pos[size_t(idx[3 * t]) * 3];
        const float* p1 = &pos[size_t(idx[3 * t + 1]) * 3];
        const float* p2 = &pos[size_t(idx[3 * t + 2]) * 3];
        const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]},
                     e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        ibvr::formats::BspNode node;
        for (int i = 0; i < 3; ++i) node.plane[i] = float(n[i] / l);
        node.plane[3] = float(-(n[0] * p0[0] + n[1] * p0[1] + n[2] * p0[2]) / l);
        node.back = t + 1 < nt ? int32_t(t + 1) : -1;
        node.first_triangle = t;
        node.triangle_count = 1;
        a.bsp.push_back(node);
    }
    // rings:6:4: latitudes -10, -6, -2, 2, 6, 10; 90 azimuths; distance fitting the unit sphere in 30 degrees.
    const double dist = 1.0 / std::sin(15 * kPi / 180) * 1.02;
    for (int r = 0; r < 6; ++r)
        for (int k = 0; k < 90; ++k) {
            double e[3];
            orbit(-10 + 4 * r, 4 * k, dist, e);
            a.cameras.push_back(lookAt(e, 256));
        }
    const uint32_t nv = a.proxy.vertexCount(), views = uint32_t(a.cameras.size());
    a.visibility.view_count = views;
    a.visibility.words_per_vertex = (views + 63) / 64;
    a.visibility.bits.assign(size_t(nv) * a.visibility.words_per_vertex, 0);
    for (uint32_t v = 0; v < nv; ++v)
        for (uint32_t k = 0; k < views; ++k) {
            const float* p = &pos[size_t(v) * 3];
            const double* e = a.cameras[k].eye;
            if ((e[0] - p[0]) * p[0] + (e[1] - p[1]) * p[1] + (e[2] - p[2]) * p[2] > 0)
                a.visibility.bits[size_t(v) * a.visibility.words_per_vertex + k / 64] |= uint64_t(1) << (k % 64);
        }
    // Key views: the front hit of each pixel ray with the unit sphere, shaded by position (bands
    // that make blending errors visible), 60% opaque, premultiplied; cropped to the sphere.
    for (uint32_t k = 0; k < views; ++k) {
        const Camera& c = a.cameras[k];
        const double* e = c.eye;
        double n[3] = {-e[0], -e[1], -e[2]};
        const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (double& x : n) x /= nl;
        double u[3] = {n[1], -n[0], 0};  // N x (0,0,1)
        const double ul = std::sqrt(u[0] * u[0] + u[1] * u[1]);
        for (double& x : u) x /= ul;
        const double v[3] = {u[1] * n[2] - u[2] * n[1], u[2] * n[0] - u[0] * n[2], u[0] * n[1] - u[1] * n[0]};
        const double t = std::tan(c.fov_deg * kPi / 360);
        std::vector<uint8_t> full(size_t(c.width) * c.height * 4, 0);
        uint32_t x0 = c.width, y0 = c.height, x1 = 0, y1 = 0;
        for (uint32_t j = 0; j < c.height; ++j)
            for (uint32_t i = 0; i < c.width; ++i) {
                const double sx = (2 * (i + 0.5) / c.width - 1) * t, sy = (1 - 2 * (j + 0.5) / c.height) * t;
                double d[3] = {n[0] + sx * u[0] + sy * v[0], n[1] + sx * u[1] + sy * v[1],
                               n[2] + sx * u[2] + sy * v[2]};
                const double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                for (double& x : d) x /= dl;
                const double b = e[0] * d[0] + e[1] * d[1] + e[2] * d[2];
                const double disc = b * b - (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] - 1);
                if (disc < 0) continue;
                const double s = -b - std::sqrt(disc);
                const double h[3] = {e[0] + s * d[0], e[1] + s * d[1], e[2] + s * d[2]};
                const double alpha = 0.6;
                const double r = 0.5 + 0.5 * std::sin(8 * h[0]), g = 0.5 + 0.5 * std::sin(8 * h[1] + 1),
                             bl = 0.5 + 0.5 * std::sin(8 * h[2] + 2);
                uint8_t* px = &full[(size_t(j) * c.width + i) * 4];
                px[0] = uint8_t(std::lround(r * alpha * 255));
                px[1] = uint8_t(std::lround(g * alpha * 255));
                px[2] = uint8_t(std::lround(bl * alpha * 255));
                px[3] = uint8_t(std::lround(alpha * 255));
                x0 = std::min(x0, i), y0 = std::min(y0, j), x1 = std::max(x1, i + 1), y1 = std::max(y1, j + 1);
            }
        ibvr::formats::KeyViewImage img;
        img.width = c.width, img.height = c.height;
        img.crop_x = x0, img.crop_y = y0, img.crop_w = x1 - x0, img.crop_h = y1 - y0;
        img.rgba.resize(size_t(img.crop_w) * img.crop_h * 4);
        for (uint32_t j = 0; j < img.crop_h; ++j)
            std::copy(&full[((size_t(j) + y0) * c.width + x0) * 4], &full[((size_t(j) + y0) * c.width + x1) * 4],
                      &img.rgba[size_t(j) * img.crop_w * 4]);
        a.key_views.push_back(std::move(img));
    }
    return a;
}

// Built once per process; the asset's bytes are read (or made) when a benchmark first asks, so
// that BM_OpenToFirstFrame, which opens the file itself, keeps no copy in its peak memory.
struct Fixture {
    ibvr::samples::HeadlessGl gl;
    std::string gl_error;
    bool gl_ok = false;

    Fixture() { gl_ok = gl.init(&gl_error); }
    static Fixture& get() {
        static Fixture f;
        return f;
    }
    const std::vector<uint8_t>& bytes() {
        if (!m_bytes.empty()) return m_bytes;
        if (const char* path = std::getenv("IBVR_BENCH_ASSET")) {
            std::ifstream f(path, std::ios::binary);
            m_bytes.assign(std::istreambuf_iterator<char>(f), {});
        } else {
            const AssetData a = makeSyntheticAsset();
            if (!ibvr::formats::encodeAsset(a, &m_bytes, 3).ok()) throw std::runtime_error("encodeAsset failed");
            if (const char* out = std::getenv("IBVR_BENCH_WRITE_ASSET")) ibvr::formats::writeAsset(out, a, 3);
        }
        return m_bytes;
    }

private:
    std::vector<uint8_t> m_bytes;
};

ibvr_asset* openAsset(benchmark::State& state) {
    ibvr_asset* asset = nullptr;
    ibvr_error err{};
    const auto& b = Fixture::get().bytes();
    if (ibvr_asset_open_memory(b.data(), b.size(), "bench.olf", nullptr, &asset, &err) != IBVR_SUCCESS)
        state.SkipWithError(err.message);
    return asset;
}

// The eye at latitude `lat` and azimuth `az` (degrees) around the point key camera 0 looks at, as far
// from it as that camera (the key views' own framing, so that two assets of one volume with
// different proxies are timed at the same cameras); without key cameras, 4 times the proxy box's
// largest half-extent from its centre. IBVR_BENCH_ZOOM=F scales that distance (0.5: zoomed in).
ibvr_view viewAt(ibvr_asset* asset, double lat, double az, uint32_t size) {
    ibvr_asset_info info{};
    double centre[3] = {0, 0, 0}, dist = 4;  // without info: the synthetic asset's framing
    ibvr_camera key{};
    if (ibvr_asset_get_camera(asset, 0, &key) == IBVR_SUCCESS) {
        dist = 0;
        for (int i = 0; i < 3; ++i) {
            centre[i] = key.at[i];
            dist += (key.eye[i] - key.at[i]) * (key.eye[i] - key.at[i]);
        }
        dist = std::sqrt(dist);
    } else if (ibvr_asset_get_info(asset, &info) == IBVR_SUCCESS) {
        double ext = 0;
        for (int i = 0; i < 3; ++i) {
            centre[i] = 0.5 * (double(info.bounds_min[i]) + double(info.bounds_max[i]));
            ext = std::max(ext, 0.5 * (double(info.bounds_max[i]) - double(info.bounds_min[i])));
        }
        dist = 4.0 * ext;
    }
    if (const char* zoom = std::getenv("IBVR_BENCH_ZOOM"))
        if (const double f = std::atof(zoom); f > 0) dist *= f;
    double e[3];
    orbit(lat, az, dist, e);
    ibvr_camera c{};
    for (int i = 0; i < 3; ++i) {
        c.eye[i] = centre[i] + e[i];
        c.at[i] = centre[i];
    }
    c.up[2] = 1;
    c.fov_deg = 30;
    c.width = c.height = size;
    double n = 0, f = 0;
    ibvr_view v{};
    ibvr_asset_depth_range(asset, &c, &n, &f);
    ibvr_camera_matrices(&c, n, f, v.view, v.projection);
    return v;
}

void BM_AssetOpen(benchmark::State& state) {
    const auto& b = Fixture::get().bytes();
    uint64_t decoded = 0;
    for (auto _ : state) {
        ibvr_asset* asset = openAsset(state);
        benchmark::DoNotOptimize(asset);
        ibvr_asset_destroy(asset);
    }
    ibvr::formats::AssetReader r;
    if (r.openMemory(b.data(), b.size(), "bench.olf").ok())
        for (const auto& s : r.sections())
            if (s.name.rfind("key_view", 0) != 0 && s.name.rfind("ray_slices", 0) != 0) decoded += s.decoded_size;
    state.SetBytesProcessed(int64_t(decoded) * state.iterations());
    state.counters["file_MB"] = double(b.size()) / 1e6;
    state.counters["decoded_at_open_MB"] = double(decoded) / 1e6;
}
BENCHMARK(BM_AssetOpen)->Unit(benchmark::kMillisecond);

void BM_KeyViewDecode(benchmark::State& state) {
    const auto& b = Fixture::get().bytes();
    ibvr::formats::AssetReader r;
    if (!r.openMemory(b.data(), b.size(), "bench.olf").ok()) return state.SkipWithError("open failed");
    uint64_t bytes = 0;
    uint32_t k = 0;
    ibvr::formats::KeyViewImage img;
    for (auto _ : state) {
        if (!r.decodeKeyView(k, &img).ok()) return state.SkipWithError("decode failed");
        bytes += img.rgba.size();
        k = (k + 1) % r.keyViewCount();
    }
    state.SetBytesProcessed(int64_t(bytes));
}
BENCHMARK(BM_KeyViewDecode)->Unit(benchmark::kMillisecond);

// Open -> first frame, as a host starts: the asset opened (from IBVR_BENCH_ASSET's file, or the
// synthetic asset's bytes in memory), a renderer created, the first draw (decoding and uploading
// the views it needs) and glFinish. Arg 0: the output size; arg 1: 1 for
// IBVR_RENDERER_ALLOCATE_ALL_SLOTS (every slot allocated at create, the 0.1 behaviour), 0 for the
// default (slots allocated as the draw needs them); arg 2: 0 for IBVR_RENDERER_NO_THREADS (every
// view decoded on the drawing thread), 1 for the default (the first draw's views decoded on a
// helper thread while the slot arrays are created). Counters: the time of each step, the slots
// and GPU memory after the frame, the views the frame wanted.
void BM_OpenToFirstFrame(benchmark::State& state) {
    Fixture& fx = Fixture::get();
    if (!fx.gl_ok) return state.SkipWithError(fx.gl_error.c_str());
    const uint32_t size = uint32_t(state.range(0));
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    fb.create(size, size, &err);
    ibvr_renderer_create_info info{};
    info.struct_size = sizeof(info);
    info.flags =
        (state.range(1) ? IBVR_RENDERER_ALLOCATE_ALL_SLOTS : 0u) | (state.range(2) ? 0u : IBVR_RENDERER_NO_THREADS);
    const char* path = std::getenv("IBVR_BENCH_ASSET");
    using Clock = std::chrono::steady_clock;
    auto ms = [](Clock::time_point a, Clock::time_point b) {
        return std::chrono::duration<double, std::milli>(b - a).count();
    };
    double open_ms = 0, create_ms = 0, draw_ms = 0;
    ibvr_frame_stats st{};
    st.struct_size = sizeof(st);
    for (auto _ : state) {
        const Clock::time_point t0 = Clock::now();
        ibvr_asset* asset = nullptr;
        ibvr_error e{};
        const ibvr_result opened =
            path ? ibvr_asset_open_file(path, nullptr, &asset, &e)
                 : ibvr_asset_open_memory(fx.bytes().data(), fx.bytes().size(), "bench.olf", nullptr, &asset, &e);
        if (opened != IBVR_SUCCESS) return state.SkipWithError(e.message);
        const Clock::time_point t1 = Clock::now();
        ibvr_renderer* r = nullptr;
        if (ibvr_renderer_create(asset, &info, &r, &e) != IBVR_SUCCESS) return state.SkipWithError(e.message);
        glFinish();
        const Clock::time_point t2 = Clock::now();
        const ibvr_view v = viewAt(asset, 3, 10, size);
        fb.bind();
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_renderer_draw(r, &v);
        glFinish();
        const Clock::time_point t3 = Clock::now();
        open_ms += ms(t0, t1), create_ms += ms(t1, t2), draw_ms += ms(t2, t3);
        ibvr_renderer_get_stats(r, &st);
        state.PauseTiming();
        ibvr_renderer_destroy(r);
        ibvr_asset_destroy(asset);
        glFinish();
        state.ResumeTiming();
    }
    const double n = double(state.iterations());
    state.counters["open_ms"] = open_ms / n;
    state.counters["create_ms"] = create_ms / n;
    state.counters["draw_ms"] = draw_ms / n;
    state.counters["slots"] = st.slot_count;
    state.counters["texture_MiB"] = double(st.texture_bytes) / (1 << 20);
    state.counters["views_wanted"] = st.views_wanted;
    // The process's peak resident memory so far (llvmpipe's textures live there): meaningful per
    // mode when each runs in its own process (bench/bench_startup.sh).
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    state.counters["peak_rss_MiB"] = double(usage.ru_maxrss) / 1024;
}
BENCHMARK(BM_OpenToFirstFrame)
    ->ArgsProduct({{256, 512}, {0, 1}, {1, 0}})
    ->ArgNames({"size", "allocate_all", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5)
    ->UseRealTime();

// The runtime fills the empty texels of each depth slot it uploads (depth_fill.h). The slot of a
// KxK key view is (K+2)^2; here the content is a disc of radius 0.4 K in its middle, with depth
// codes that vary across it, as a CT head's key view has (about half of the slot empty).
void BM_DepthFill(benchmark::State& state) {
    const uint32_t k = uint32_t(state.range(0)), w = k + 2;
    std::vector<uint16_t> content(size_t(w) * w, 0), codes;
    for (uint32_t y = 0; y < w; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            const double dx = x - w / 2.0, dy = y - w / 2.0;
            if (dx * dx + dy * dy < 0.16 * k * k)
                content[size_t(y) * w + x] = uint16_t(0x3000 + (x * 7 + y * 3) % 0x0c00);
        }
    std::vector<uint32_t> scratch(content.size());
    for (auto _ : state) {
        state.PauseTiming();
        codes = content;
        state.ResumeTiming();
        benchmark::DoNotOptimize(ibvr::runtime::fillEmptyDepthCodes(codes.data(), w, w, scratch.data()));
    }
    state.SetItemsProcessed(int64_t(state.iterations()) * w * w);
}
BENCHMARK(BM_DepthFill)->Arg(256)->Arg(512)->Unit(benchmark::kMillisecond);

// Steady frames: the eye orbits a quarter degree per frame between the key-view rings (so the view
// selection and blending change every frame, as when a user drags the view).
void BM_SteadyFrame(benchmark::State& state) {
    Fixture& fx = Fixture::get();
    if (!fx.gl_ok) return state.SkipWithError(fx.gl_error.c_str());
    const uint32_t size = uint32_t(state.range(0));
    ibvr_asset* asset = openAsset(state);
    ibvr_renderer_create_info info{};
    info.struct_size = sizeof info;
    info.texture_memory_cap = uint64_t(state.range(1)) << 20;
    info.views_per_vertex = uint32_t(state.range(3));
    ibvr_renderer* r = nullptr;
    ibvr_error e{};
    if (ibvr_renderer_create(asset, &info, &r, &e) != IBVR_SUCCESS) return state.SkipWithError(e.message);
    ibvr::samples::OffscreenFramebuffer fb;
    std::string err;
    fb.create(size, size, &err);
    double az = 10;
    for (int i = 0; i < 30; ++i) {  // warm up: views around the start resident (and the programs built)
        ibvr_view v = viewAt(asset, 3, az, size);
        v.flags |= (state.range(2) ? IBVR_DRAW_CUBIC : 0u) | (state.range(4) ? 0u : IBVR_DRAW_NO_MINIFY);
        fb.bind();
        ibvr_renderer_draw(r, &v);
    }
    glFinish();
    uint64_t tris = 0, uploads = 0;
    const uint32_t filter = (state.range(2) ? IBVR_DRAW_CUBIC : 0u) | (state.range(4) ? 0u : IBVR_DRAW_NO_MINIFY);
    for (auto _ : state) {
        az += 0.25;
        ibvr_view v = viewAt(asset, 3, az, size);
        v.flags |= filter;
        fb.bind();
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        ibvr_renderer_draw(r, &v);
        glFinish();
        ibvr_frame_stats st{};
        ibvr_renderer_get_stats(r, &st);
        tris += st.triangles_drawn;
        uploads += st.uploads;
    }
    state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["triangles"] = double(tris) / double(state.iterations());
    state.counters["uploads_per_frame"] = double(uploads) / double(state.iterations());
    ibvr_renderer_destroy(r);
    ibvr_asset_destroy(asset);
}
// cubic: 1 draws with IBVR_DRAW_CUBIC (bicubic key-view lookups); views: views_per_vertex (3 or 4,
// the default); minify: 0 draws with IBVR_DRAW_NO_MINIFY (one tap where the key views are minified,
// which at the default framing they are not: IBVR_BENCH_ZOOM=4 at 512^2 makes a pixel 2 texels).
BENCHMARK(BM_SteadyFrame)
    ->ArgNames({"size", "cap_MiB", "cubic", "views", "minify"})
    ->Args({512, 0, 0, 3, 1})
    ->Args({512, 0, 1, 3, 1})
    ->Args({1024, 0, 0, 3, 1})
    ->Args({1024, 0, 1, 3, 1})
    ->Args({512, 32, 0, 3, 1})
    ->Args({512, 0, 0, 4, 1})
    ->Args({1024, 0, 0, 4, 1})
    ->Args({512, 0, 1, 4, 1})
    ->Args({1024, 0, 1, 4, 1})
    ->Args({512, 0, 0, 4, 0})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// The reference: direct ray casting of an n^3 volume (a smooth blob field; transfer function a
// ramp) at 512^2, same camera distance and field of view.
void BM_RayCastGl(benchmark::State& state) {
    Fixture& fx = Fixture::get();
    if (!fx.gl_ok) return state.SkipWithError(fx.gl_error.c_str());
    const uint32_t n = uint32_t(state.range(0)), size = 512;
    std::vector<uint8_t> vox(size_t(n) * n * n);
    for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
            for (uint32_t x = 0; x < n; ++x) {
                const double px = 2.0 * x / (n - 1) - 1, py = 2.0 * y / (n - 1) - 1, pz = 2.0 * z / (n - 1) - 1;
                const double r2 = px * px + py * py + pz * pz;
                const double f =
                    std::exp(-3 * r2) * (0.75 + 0.25 * std::sin(9 * px) * std::sin(9 * py) * std::sin(9 * pz));
                vox[(size_t(z) * n + y) * n + x] = uint8_t(std::clamp(f * 255, 0.0, 255.0));
            }
    std::vector<uint8_t> tf(256 * 4);
    for (int i = 0; i < 256; ++i) {
        tf[size_t(i) * 4 + 0] = uint8_t(i);
        tf[size_t(i) * 4 + 1] = uint8_t(255 - i / 2);
        tf[size_t(i) * 4 + 2] = uint8_t(128);
        tf[size_t(i) * 4 + 3] = uint8_t(i < 40 ? 0 : (i - 40) / 8);
    }
    ibvr::bench::GlRayCaster rc;
    std::string err;
    if (!rc.init(n, vox, tf, 2.0f / 255.0f, &err)) return state.SkipWithError(err.c_str());
    ibvr::samples::OffscreenFramebuffer fb;
    fb.create(size, size, &err);
    double e[3];
    orbit(3, 10, 4.0 * std::sqrt(3.0), e);  // the box's bounding sphere (radius sqrt 3) fits as the light field's does
    ibvr_camera c{};
    for (int i = 0; i < 3; ++i) c.eye[i] = e[i];
    c.up[2] = 1;
    c.fov_deg = 30;
    c.width = c.height = size;
    float view[16], proj[16];
    ibvr_camera_matrices(&c, 0.1, 20, view, proj);
    fb.bind();
    rc.draw(view, proj);
    glFinish();
    for (auto _ : state) {
        fb.bind();
        glClear(GL_COLOR_BUFFER_BIT);
        rc.draw(view, proj);
        glFinish();
    }
    state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
    state.SetItemsProcessed(int64_t(state.iterations()) * size * size);
}
BENCHMARK(BM_RayCastGl)
    ->Arg(64)
    ->Arg(128)
    ->Arg(256)
    ->Arg(512)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
