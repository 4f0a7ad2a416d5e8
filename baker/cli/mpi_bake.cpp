// baker/cli/mpi_bake.cpp: the bake over MPI ranks (mpi_bake.h). MPI is used for four things only:
// rank and size, an all-reduce of "did my shard succeed", the parts' bytes to rank 0 (point to point,
// in chunks below 2^31 bytes), and an all-reduce of "was the asset written". A rank that dies makes
// the launcher end the job; rank 0 writes atomically at the very end, so no asset is left.
#include "mpi_bake.h"

#include "command.h"

#include <ibvr/baker/part.h>
#include <ibvr/formats/file_write.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

#ifdef IBVR_HAVE_MPI
#include <mpi.h>
#endif

namespace ibvr::cli {

bool launchedByMpiLauncher() {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"}) {
        const char* v = std::getenv(name);
        if (v && std::atoi(v) > 1) return true;
    }
    return false;
}

#ifndef IBVR_HAVE_MPI

int bakeOverMpi(baker::BakeParams, const std::string&,
                const std::function<void(const baker::BakeReport&, uint64_t, unsigned)>&) {
    return fail(
        "bake: started by an MPI launcher, but this ibvr-bake was built without MPI "
        "(install libopenmpi-dev and rebuild, or use --shard K/N and merge)");
}

#else

namespace {

constexpr int kTagSize = 1, kTagBytes = 2;
constexpr size_t kChunk = size_t(1) << 30;

void sendBytes(const std::vector<uint8_t>& bytes) {
    uint64_t size = bytes.size();
    MPI_Send(&size, 1, MPI_UINT64_T, 0, kTagSize, MPI_COMM_WORLD);
    for (size_t at = 0; at < bytes.size(); at += kChunk)
        MPI_Send(bytes.data() + at, int(std::min(kChunk, bytes.size() - at)), MPI_BYTE, 0, kTagBytes, MPI_COMM_WORLD);
}

// Every rank's bytes must be received (a sender blocks until they are), so a part too large to take
// ends the job instead.
void receiveBytes(int rank, std::vector<uint8_t>* bytes) {
    uint64_t size = 0;
    MPI_Recv(&size, 1, MPI_UINT64_T, rank, kTagSize, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (size > formats::AssetLimits{}.max_file_bytes) {
        std::fprintf(stderr, "ibvr-bake: rank %d: part of %llu bytes exceeds the asset limit\n", rank,
                     static_cast<unsigned long long>(size));
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    bytes->resize(size_t(size));
    for (size_t at = 0; at < bytes->size(); at += kChunk)
        MPI_Recv(bytes->data() + at, int(std::min(kChunk, bytes->size() - at)), MPI_BYTE, rank, kTagBytes,
                 MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

// 1 on every rank when any rank passes 1.
int anyFailed(int mine) {
    int any = 0;
    MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return any;
}

}  // namespace

int bakeOverMpi(baker::BakeParams p, const std::string& out,
                const std::function<void(const baker::BakeReport&, uint64_t, unsigned)>& summary) {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    p.shard = {uint32_t(rank), uint32_t(size)};
    if (rank != 0) p.progress = nullptr;  // one progress display, rank 0's

    baker::BakeReport report;
    baker::BakePart part;
    formats::Status s = baker::bakePart(p, &part, &report);
    std::vector<uint8_t> bytes;
    if (s.ok()) s = baker::encodePart(part, &bytes);
    if (!s.ok()) std::fprintf(stderr, "ibvr-bake: rank %d: %s\n", rank, s.message.c_str());
    if (anyFailed(s.ok() ? 0 : 1)) {
        MPI_Finalize();
        return 1;
    }
    // Rank 0 gathers, merges and writes; then everyone learns whether that worked.
    uint64_t asset_bytes = 0;
    formats::Status written = formats::Status::success();
    if (rank != 0) {
        sendBytes(bytes);
    } else {
        std::vector<baker::BakePart> parts(static_cast<size_t>(size));
        std::vector<std::string> names(static_cast<size_t>(size));
        parts[0] = std::move(part);
        names[0] = "rank 0";
        for (int r = 1; r < size; ++r) {
            names[size_t(r)] = "rank " + std::to_string(r);
            std::vector<uint8_t> received;
            receiveBytes(r, &received);
            if (written.ok())
                written = baker::decodePart(received.data(), received.size(), names[size_t(r)], &parts[size_t(r)]);
        }
        std::vector<uint8_t> asset;
        if (written.ok()) written = baker::mergeParts(parts, names, &asset);
        if (written.ok()) written = formats::writeFileAtomic(out, asset.data(), asset.size());
        if (!written.ok()) std::fprintf(stderr, "ibvr-bake: %s\n", written.message.c_str());
        asset_bytes = asset.size();
    }
    const int failed = anyFailed(written.ok() ? 0 : 1);
    if (!failed && rank == 0 && summary) summary(report, asset_bytes, unsigned(size));
    MPI_Finalize();
    return failed ? 1 : 0;
}

#endif

}  // namespace ibvr::cli
