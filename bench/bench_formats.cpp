// bench/bench_formats.cpp: .olf throughput — open (header, table, small sections), decode of
// every key view, and encode — on a synthetic asset shaped like a baked CT: 64 views of 256^2,
// cropped, smooth premultiplied content with a transparent surround. Bytes processed are DECODED
// bytes (what the runtime uploads), so MB/s compares across compression levels.
//
// BM_KeyViewFilter/C and BM_KeyViewDecode/C compare the writer's two row-filter choices for key
// views (C = 0: per-row min |residual|, the 1.0 writer; 1: None, the current writer): stored bytes at
// zstd 19, and the decode cost (zstd + unfilter) per view. On $IBVR_BENCH_ASSET's key views (a baked
// .olf) when set, else on the synthetic asset.
#include <ibvr/formats/row_filter.h>

#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/asset_writer.h>

#include <benchmark/benchmark.h>
#include <zstd.h>

#include <cmath>
#include <cstdlib>

using namespace ibvr::formats;

namespace {

AssetData syntheticAsset(uint32_t views, uint32_t size) {
    AssetData a;
    a.metadata_json = "{\"generator\":\"bench_formats\"}";
    a.proxy.positions = {1, 1, 1, -1, -1, 1, -1, 1, -1, 1, -1, -1};
    a.proxy.indices = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
    BspNode n;
    n.plane[2] = 1;
    n.triangle_count = 4;
    a.bsp = {n};
    a.visibility.view_count = views;
    a.visibility.words_per_vertex = (views + 63) / 64;
    a.visibility.bits.assign(4 * a.visibility.words_per_vertex, 0);
    for (uint32_t v = 0; v < views; ++v) {
        Camera c;
        const double t = 2 * M_PI * v / views;
        c.eye[0] = 5 * std::cos(t);
        c.eye[1] = 5 * std::sin(t);
        c.eye[2] = 1;
        c.at[0] = c.at[1] = c.at[2] = 0;
        c.up[0] = 0;
        c.up[1] = 0;
        c.up[2] = 1;
        c.width = c.height = size;
        a.cameras.push_back(c);
        KeyViewImage k;
        k.width = k.height = size;
        k.crop_x = k.crop_y = size / 8;
        k.crop_w = k.crop_h = size - size / 4;
        k.rgba.resize(size_t(k.crop_w) * k.crop_h * 4);
        for (uint32_t y = 0; y < k.crop_h; ++y)
            for (uint32_t x = 0; x < k.crop_w; ++x) {
                // A soft blob with fine "tissue" texture, like a unshaded CT key view.
                const double dx = (x - k.crop_w / 2.0) / k.crop_w, dy = (y - k.crop_h / 2.0) / k.crop_h;
                const double r = std::sqrt(dx * dx + dy * dy);
                const double alpha =
                    r < 0.5 ? (1 - 2 * r) * (0.8 + 0.2 * std::sin(x * 0.7 + v) * std::cos(y * 0.5)) : 0;
                uint8_t* p = &k.rgba[(size_t(y) * k.crop_w + x) * 4];
                p[3] = uint8_t(std::lround(255 * alpha));
                p[0] = uint8_t(p[3] * 0.9);
                p[1] = uint8_t(p[3] * 0.7);
                p[2] = uint8_t(p[3] * 0.6);
            }
        a.key_views.push_back(std::move(k));
    }
    return a;
}

uint64_t decodedBytes(const AssetData& a) {
    uint64_t n = 0;
    for (const auto& k : a.key_views) n += k.rgba.size();
    return n;
}

const std::vector<uint8_t>& encoded(int level) {
    static std::vector<uint8_t> cache[23];
    if (cache[level].empty()) (void)encodeAsset(syntheticAsset(64, 256), &cache[level], level);
    return cache[level];
}

void BM_OpenAndDecodeAll(benchmark::State& state) {
    const int level = int(state.range(0));
    const std::vector<uint8_t>& bytes = encoded(level);
    uint64_t decoded = 0;
    for (auto _ : state) {
        AssetReader r;
        if (!r.openMemory(bytes.data(), bytes.size(), "bench.olf").ok()) state.SkipWithError("open failed");
        KeyViewImage k;
        decoded = 0;
        for (uint32_t v = 0; v < r.keyViewCount(); ++v) {
            if (!r.decodeKeyView(v, &k).ok()) state.SkipWithError("decode failed");
            decoded += k.rgba.size();
        }
        benchmark::DoNotOptimize(k.rgba.data());
    }
    state.SetBytesProcessed(int64_t(state.iterations() * decoded));
    state.counters["file_MB"] = double(bytes.size()) / 1e6;
    state.counters["ratio"] = double(decoded) / double(bytes.size());
}
BENCHMARK(BM_OpenAndDecodeAll)->Arg(3)->Arg(19)->Unit(benchmark::kMillisecond);

void BM_Verify(benchmark::State& state) {
    const std::vector<uint8_t>& bytes = encoded(19);
    AssetReader r;
    if (!r.openMemory(bytes.data(), bytes.size(), "bench.olf").ok()) state.SkipWithError("open failed");
    for (auto _ : state)
        if (!r.verify().ok()) state.SkipWithError("verify failed");
    state.SetBytesProcessed(int64_t(state.iterations() * bytes.size()));
}
BENCHMARK(BM_Verify)->Unit(benchmark::kMillisecond);

void BM_Encode(benchmark::State& state) {
    const AssetData a = syntheticAsset(16, 256);
    std::vector<uint8_t> out;
    for (auto _ : state)
        if (!encodeAsset(a, &out, int(state.range(0))).ok()) state.SkipWithError("encode failed");
    state.SetBytesProcessed(int64_t(state.iterations() * decodedBytes(a)));
    state.counters["file_MB"] = double(out.size()) / 1e6;
}
BENCHMARK(BM_Encode)->Arg(3)->Arg(19)->Unit(benchmark::kMillisecond)->UseRealTime();  // frames encode on worker threads

const std::vector<KeyViewImage>& filterBenchViews() {
    static std::vector<KeyViewImage> views;
    if (!views.empty()) return views;
    const char* path = std::getenv("IBVR_BENCH_ASSET");
    AssetReader r;
    if (path && *path && r.openFile(path).ok()) {
        views.resize(r.keyViewCount());
        for (uint32_t v = 0; v < r.keyViewCount(); ++v)
            if (!r.decodeKeyView(v, &views[v]).ok()) views[v] = KeyViewImage{};
    } else {
        views = syntheticAsset(64, 256).key_views;
    }
    return views;
}

struct FilteredFrames {
    std::vector<std::vector<uint8_t>> frames;  // zstd frames of the filtered rows
    uint64_t raw = 0, stored = 0;
};

const FilteredFrames& filteredFrames(int choice) {
    static FilteredFrames cache[2];
    FilteredFrames& f = cache[choice];
    if (!f.frames.empty()) return f;
    for (const KeyViewImage& k : filterBenchViews()) {
        std::vector<uint8_t> rows;
        filterRows(k.rgba.data(), k.crop_w, k.crop_h, &rows,
                   choice ? RowFilterChoice::None : RowFilterChoice::MinAbsResidual);
        std::vector<uint8_t> z(ZSTD_compressBound(rows.size()));
        z.resize(ZSTD_compress(z.data(), z.size(), rows.data(), rows.size(), 19));
        f.raw += k.rgba.size();
        f.stored += z.size();
        f.frames.push_back(std::move(z));
    }
    return f;
}

void BM_KeyViewFilter(benchmark::State& state) {
    const int choice = int(state.range(0));
    const auto& views = filterBenchViews();
    std::vector<uint8_t> rows;
    size_t i = 0;
    for (auto _ : state) {
        const KeyViewImage& k = views[i++ % views.size()];
        rows.clear();
        filterRows(k.rgba.data(), k.crop_w, k.crop_h, &rows,
                   choice ? RowFilterChoice::None : RowFilterChoice::MinAbsResidual);
        benchmark::DoNotOptimize(rows.data());
    }
    const FilteredFrames& f = filteredFrames(choice);
    state.counters["views"] = double(views.size());
    state.counters["stored_MB_zstd19"] = double(f.stored) / 1e6;
    state.counters["ratio"] = double(f.raw) / double(f.stored);
}
BENCHMARK(BM_KeyViewFilter)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_KeyViewDecode(benchmark::State& state) {
    const FilteredFrames& f = filteredFrames(int(state.range(0)));
    const auto& views = filterBenchViews();
    std::vector<uint8_t> rows, rgba;
    uint64_t bytes = 0;
    size_t i = 0;
    for (auto _ : state) {
        const size_t v = i++ % views.size();
        const KeyViewImage& k = views[v];
        rows.resize(filteredSize(k.crop_w, k.crop_h));
        rgba.resize(k.rgba.size());
        if (ZSTD_isError(ZSTD_decompress(rows.data(), rows.size(), f.frames[v].data(), f.frames[v].size())))
            state.SkipWithError("zstd failed");
        uint32_t bad = 0;
        if (!unfilterRows(rows.data(), k.crop_w, k.crop_h, rgba.data(), &bad)) state.SkipWithError("unfilter");
        bytes += rgba.size();
    }
    state.SetBytesProcessed(int64_t(bytes));
}
BENCHMARK(BM_KeyViewDecode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
