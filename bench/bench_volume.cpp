// bench/bench_volume.cpp: volume load throughput (decoded bytes per second) on the shared 256^3
// bonsai ($IBVR_DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd, gzip), from the file and from memory,
// and of a raw-encoded copy written at start-up (decode without inflate).
//   IBVR_DATA=/work/shared/data bench_volume
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/volume.h>

#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {

std::string bonsaiPath() {
    const char* root = std::getenv("IBVR_DATA");
    if (!root) return {};
    std::string p = std::string(root) + "/volumes/ct_bonsai_256x256x256_uint8.nrrd";
    return std::ifstream(p).good() ? p : std::string();
}

void loadFile(benchmark::State& state, const std::string& path) {
    if (path.empty()) {
        state.SkipWithError("IBVR_DATA not set or the bonsai volume is missing");
        return;
    }
    uint64_t bytes = 0;
    for (auto _ : state) {
        std::unique_ptr<ibvr::baker::Volume> v;
        ibvr::formats::Status s = ibvr::baker::loadVolume(path, &v);
        if (!s.ok()) {
            state.SkipWithError(s.message.c_str());
            return;
        }
        bytes = v->info().voxelCount() * ibvr::baker::scalarTypeSize(v->info().source_type);
        benchmark::DoNotOptimize(v.get());
    }
    state.SetBytesProcessed(int64_t(state.iterations() * bytes));
}

void BM_LoadBonsaiGzipFile(benchmark::State& state) { loadFile(state, bonsaiPath()); }

void BM_LoadBonsaiRawFile(benchmark::State& state) {
    static std::string raw_path;
    if (raw_path.empty() && !bonsaiPath().empty()) {
        std::unique_ptr<ibvr::baker::Volume> v;
        if (!ibvr::baker::loadVolume(bonsaiPath(), &v).ok()) return state.SkipWithError("bonsai did not load");
        raw_path = "/tmp/ibvr_bench_bonsai_raw_" + std::to_string(::getpid()) + ".nrrd";
        ibvr::baker::NrrdWriteOptions o;
        o.gzip = false;
        if (!ibvr::baker::writeNrrd(raw_path, *v, o).ok()) return state.SkipWithError("cannot write the raw copy");
        std::atexit([] { std::remove(raw_path.c_str()); });
    }
    loadFile(state, raw_path);
}

void BM_ParseBonsaiGzipFromMemory(benchmark::State& state) {
    const std::string path = bonsaiPath();
    if (path.empty()) return state.SkipWithError("IBVR_DATA not set or the bonsai volume is missing");
    std::stringstream ss;
    ss << std::ifstream(path, std::ios::binary).rdbuf();
    const std::string bytes = ss.str();
    uint64_t decoded = 0;
    for (auto _ : state) {
        std::unique_ptr<ibvr::baker::Volume> v;
        if (!ibvr::baker::parseVolumeFromMemory(bytes.data(), bytes.size(), path, ibvr::baker::VolumeFormat::Auto, &v)
                 .ok())
            return state.SkipWithError("parse failed");
        decoded = v->info().voxelCount();
        benchmark::DoNotOptimize(v.get());
    }
    state.SetBytesProcessed(int64_t(state.iterations() * decoded));
}

BENCHMARK(BM_LoadBonsaiGzipFile)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LoadBonsaiRawFile)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseBonsaiGzipFromMemory)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
