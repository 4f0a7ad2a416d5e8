// baker/cli/mpi_bake.h: `mpirun -np N ibvr-bake bake ...` (docs/distributed.md). Rank r bakes shard
// r of N (part.h) and sends its part to rank 0, which merges and writes the asset: the bytes of the
// one-process bake for every N. Built with MPI when CMake finds it (IBVR_WITH_MPI); without it,
// ibvr-bake started by an MPI launcher refuses to bake rather than have N processes bake the whole
// asset each.
#pragma once

#include <ibvr/baker/bake.h>

#include <functional>
#include <string>

namespace ibvr::cli {

// True when an MPI launcher started this process with more than one rank (Open MPI, MPICH/PMI, PMIx
// environment variables).
bool launchedByMpiLauncher();

// The whole bake over the launcher's ranks; the exit status for this process (0 on every rank when
// the asset was written, 1 on every rank otherwise). `summary` runs on rank 0 after the write.
int bakeOverMpi(baker::BakeParams params, const std::string& out,
                const std::function<void(const baker::BakeReport&, uint64_t asset_bytes, unsigned ranks)>& summary);

}  // namespace ibvr::cli
