// baker/cli/mpi_bake.cpp: the bake over MPI ranks (mpi_bake.h). MPI is used for these things only:
// rank and size, the proxy from rank 0 to the others (non-blocking broadcasts, ProxyExchange), the
// views balanced at run time (small point-to-point announcements, ViewQueue), gathers of how many
// views each rank rendered, how long its stages took and its colour steps, an all-reduce of "did my shard succeed", the
// parts' bytes to rank 0 (point to point, in chunks below 2^31 bytes), and an all-reduce of "was the asset written". A
// rank that dies makes the launcher end the job; rank 0 writes atomically at the very end, so no asset is left.
#include "mpi_bake.h"

#include "command.h"

#include <ibvr/baker/part.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/olf_layout.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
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

// The proxy from rank 0 to the other ranks by two non-blocking broadcasts (its sizes, then its
// bytes), so the others render their views' slices while rank 0 builds it instead of every rank
// building the same proxy. Every rank completes both broadcasts (finish) whatever happened to its
// bake, so no rank waits for ever; rank 0 announces a failure with sizes that say so.
class ProxyExchange {
public:
    explicit ProxyExchange(int rank) : m_rank(rank) {
        if (m_rank != 0) post(m_sizes, 2 * sizeof(uint64_t));  // early, so rank 0's broadcast goes out at once
    }
    ~ProxyExchange() { finish(); }

    // Rank 0, once: the outcome of its proxy stage.
    void share(const formats::Status& s, const std::string& ply, const std::string& meta) {
        if (m_posted != 0) return;
        const bool ok = s.ok() && ply.size() + meta.size() <= kMaxBytes;
        m_sizes[0] = ok ? ply.size() : kFailed;
        m_sizes[1] = ok ? meta.size() : 0;
        post(m_sizes, 2 * sizeof(uint64_t));
        if (!ok) return;
        m_bytes = ply + meta;
        post(m_bytes.data(), m_bytes.size());
        // Complete both now: a non-blocking collective progresses only inside MPI calls, and this
        // rank makes none until its views are done. The others take the bytes at their next view.
        complete(0, true);
        complete(1, true);
    }

    // The other ranks: the proxy once it is there (*ready), without waiting unless `wait`.
    formats::Status fetch(bool wait, std::string* ply, std::string* meta, bool* ready) {
        *ready = false;
        if (!complete(0, wait)) return formats::Status::success();
        if (m_sizes[0] == kFailed)
            return formats::Status::error("proxy: rank 0 could not build it (its message above)");
        if (m_sizes[0] + m_sizes[1] > kMaxBytes) return formats::Status::error("proxy: announced size out of range");
        if (m_posted == 1) {
            m_bytes.resize(size_t(m_sizes[0] + m_sizes[1]));
            post(m_bytes.data(), m_bytes.size());
        }
        complete(1, true);  // rank 0 waits in its broadcast until this rank takes the bytes
        *ply = m_bytes.substr(0, size_t(m_sizes[0]));
        *meta = m_bytes.substr(size_t(m_sizes[0]));
        *ready = true;
        return formats::Status::success();
    }

    // Completes every broadcast this rank has to take part in.
    void finish() {
        if (m_rank == 0 && m_posted == 0) share(formats::Status::error("no proxy"), "", "");
        if (m_rank != 0) {
            complete(0, true);
            if (m_posted == 1 && m_sizes[0] != kFailed && m_sizes[0] + m_sizes[1] <= kMaxBytes) {
                m_bytes.resize(size_t(m_sizes[0] + m_sizes[1]));
                post(m_bytes.data(), m_bytes.size());
            }
        }
        for (int i = 0; i < m_posted; ++i) complete(i, true);
    }

private:
    static constexpr uint64_t kFailed = ~uint64_t(0), kMaxBytes = uint64_t(1) << 30;
    void post(void* data, size_t bytes) {
        MPI_Ibcast(data, int(bytes), MPI_BYTE, 0, MPI_COMM_WORLD, &m_requests[m_posted]);
        m_done[m_posted] = false;
        ++m_posted;
    }
    bool complete(int i, bool wait) {
        if (i >= m_posted) return false;
        if (!m_done[i]) {
            int flag = 0;
            if (wait) {
                MPI_Wait(&m_requests[i], MPI_STATUS_IGNORE);
                flag = 1;
            } else {
                MPI_Test(&m_requests[i], &flag, MPI_STATUS_IGNORE);
            }
            m_done[i] = flag != 0;
        }
        return m_done[i];
    }
    int m_rank = 0, m_posted = 0;
    uint64_t m_sizes[2] = {0, 0};
    std::string m_bytes;
    MPI_Request m_requests[2];
    bool m_done[2] = {false, false};
};

// Views balanced at run time (work stealing), so that rank 0, which builds the proxy first, renders
// fewer views: every rank starts with the views v % N == rank; a rank other than 0 that has done
// its own takes rank 0's not yet started ones, from the last one down. Each view a rank is about to
// take from rank 0's list (rank 0 included) is announced to every other rank first (one small
// message each); a rank checks the announcements before it takes one. Two ranks may start the same
// view at the same moment: both render it, the merge keeps one (the bytes are the same whoever
// renders a view, MergeViews::AnyShard checks that). The images do not depend on the split.
class ViewQueue {
public:
    ViewQueue(int rank, int size)
        : m_rank(rank), m_size(size), m_sent(size_t(size), 0), m_received_from(size_t(size), 0) {}
    ~ViewQueue() { finish(); }

    bool next(size_t views, size_t* view) {
        if (!m_started) {
            m_started = true;
            m_claimed.assign(views, 0);
            for (size_t v = 0; v < views; ++v) {
                if (v % size_t(m_size) == size_t(m_rank)) m_own.push_back(v);
                if (v % size_t(m_size) == 0) m_shared.push_back(v);  // rank 0's: the ones that may be taken
            }
        }
        drain();
        if (m_rank != 0 && m_own_at < m_own.size()) {
            *view = m_own[m_own_at++];
            return true;
        }
        if (m_rank == 0) {
            while (m_own_at < m_own.size() && m_claimed[m_own[m_own_at]]) ++m_own_at;
            if (m_own_at == m_own.size()) return false;
            *view = m_own[m_own_at++];
        } else {
            while (!m_shared.empty() && m_claimed[m_shared.back()]) m_shared.pop_back();
            if (m_shared.empty()) return false;
            *view = m_shared.back();
            m_shared.pop_back();
        }
        announce(*view);
        return true;
    }

    // Every rank, once, after its views (also after a failure): receives what was announced to it
    // and completes what it sent, so no message is left when MPI ends.
    void finish() {
        if (m_finished) return;
        m_finished = true;
        std::vector<uint64_t> incoming(size_t(m_size), 0);
        MPI_Alltoall(m_sent.data(), 1, MPI_UINT64_T, incoming.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD);
        for (int r = 0; r < m_size; ++r)
            for (uint64_t k = m_received_from[size_t(r)]; k < incoming[size_t(r)]; ++k) {
                uint32_t v = 0;
                MPI_Recv(&v, 1, MPI_UINT32_T, r, kTagClaim, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            }
        if (!m_requests.empty()) MPI_Waitall(int(m_requests.size()), m_requests.data(), MPI_STATUSES_IGNORE);
    }

private:
    static constexpr int kTagClaim = 3;
    void drain() {
        for (;;) {
            int flag = 0;
            MPI_Status st;
            MPI_Iprobe(MPI_ANY_SOURCE, kTagClaim, MPI_COMM_WORLD, &flag, &st);
            if (!flag) break;
            uint32_t v = 0;
            MPI_Recv(&v, 1, MPI_UINT32_T, st.MPI_SOURCE, kTagClaim, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            ++m_received_from[size_t(st.MPI_SOURCE)];
            if (v < m_claimed.size()) m_claimed[v] = 1;
        }
    }
    void announce(size_t view) {
        m_claimed[view] = 1;
        m_buffers.push_back(uint32_t(view));  // a deque: the buffers stay put while the sends run
        for (int r = 0; r < m_size; ++r) {
            if (r == m_rank) continue;
            m_requests.emplace_back();
            MPI_Isend(&m_buffers.back(), 1, MPI_UINT32_T, r, kTagClaim, MPI_COMM_WORLD, &m_requests.back());
            ++m_sent[size_t(r)];
        }
    }
    int m_rank, m_size;
    std::vector<uint8_t> m_claimed;
    std::vector<size_t> m_own, m_shared;
    size_t m_own_at = 0;
    std::vector<uint64_t> m_sent, m_received_from;  // claims sent to / received from each rank
    std::deque<uint32_t> m_buffers;
    std::vector<MPI_Request> m_requests;
    bool m_started = false, m_finished = false;
};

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
    std::vector<uint32_t> rendered_per_rank;
    std::vector<double> seconds_per_rank;  // per rank: slices, keyviews, every stage
    formats::Status s;
    {
        ProxyExchange exchange(rank);
        ViewQueue queue(rank, size);
        if (size > 1) p.next_view = [&](size_t views, size_t* v) { return queue.next(views, v); };
        if (size > 1 && rank == 0)
            p.share_proxy = [&](const formats::Status& st, const std::string& ply, const std::string& meta) {
                exchange.share(st, ply, meta);
            };
        if (size > 1 && rank != 0)
            p.fetch_proxy = [&](bool wait, std::string* ply, std::string* meta, bool* ready) {
                return exchange.fetch(wait, ply, meta, ready);
            };
        s = baker::bakePart(p, &part, &report);
        exchange.finish();
        queue.finish();
        // How the views were balanced: rank 0 prints every rank's count.
        uint32_t mine = 0;
        for (const auto& sec : part.sections) mine += sec.type == formats::layout::kTypeKeyView ? 1 : 0;
        rendered_per_rank.resize(size_t(size));
        MPI_Gather(&mine, 1, MPI_UINT32_T, rendered_per_rank.data(), 1, MPI_UINT32_T, 0, MPI_COMM_WORLD);
        // And how long each rank's own stages took (the summary's table is rank 0's): slices, key
        // views, all of them.
        double times[3] = {0, 0, 0};
        for (const auto& st : report.stages) {
            if (st.name == "slices") times[0] += st.seconds;
            if (st.name == "keyviews") times[1] += st.seconds;
            times[2] += st.seconds;
        }
        seconds_per_rank.resize(size_t(size) * 3);
        MPI_Gather(times, 3, MPI_DOUBLE, seconds_per_rank.data(), 3, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    }
    std::vector<uint8_t> bytes;
    if (s.ok()) s = baker::encodePart(part, &bytes);
    if (!s.ok()) std::fprintf(stderr, "ibvr-bake: rank %d: %s\n", rank, s.message.c_str());
    if (anyFailed(s.ok() ? 0 : 1)) {
        MPI_Finalize();
        return 1;
    }
    // With --quantize auto, the views per colour step over every rank: each view's step once
    // (a view two ranks took at the same moment has the same step in both), by a max over ranks.
    if (p.pack.colour_step == baker::kColourStepAuto) {  // every rank: the same options, all succeeded
        std::vector<uint8_t> all(report.colour_step_of_view.size(), 0);
        MPI_Reduce(report.colour_step_of_view.data(), all.data(), int(all.size()), MPI_UINT8_T, MPI_MAX, 0,
                   MPI_COMM_WORLD);
        if (rank == 0) {
            std::fill(report.colour_steps.begin(), report.colour_steps.end(), 0);
            for (uint8_t q : all)
                if (q > 0 && q < report.colour_steps.size()) ++report.colour_steps[q];
        }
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
        // With --depth-from-views the merge refines the depth planes from every rank's views.
        baker::MergeReport merged;
        baker::MergeOptions mo;
        mo.threads = p.threads;
        if (p.progress) mo.progress = [&](uint64_t d, uint64_t n) { p.progress("depth", d, n); };
        if (written.ok())
            written = baker::mergeParts(parts, names, &asset, {}, baker::MergeViews::AnyShard, &merged, mo);
        if (merged.depth_from_views) {
            report.depth_texels_moved = merged.depth_texels_moved;
            report.stages.push_back({"depth", merged.seconds_depth, merged.depth_texels_moved * sizeof(float)});
        }
        if (written.ok()) written = formats::writeFileAtomic(out, asset.data(), asset.size());
        if (!written.ok()) std::fprintf(stderr, "ibvr-bake: %s\n", written.message.c_str());
        asset_bytes = asset.size();
    }
    const int failed = anyFailed(written.ok() ? 0 : 1);
    if (!failed && rank == 0 && summary) {
        summary(report, asset_bytes, unsigned(size));
        std::string counts;
        for (uint32_t c : rendered_per_rank) counts += " " + std::to_string(c);
        std::fprintf(stderr, "  views rendered by rank 0..%d:%s (balanced at run time)\n", size - 1, counts.c_str());
        const char* what[3] = {"slices", "keyviews", "all stages"};
        for (int k = 0; k < 3; ++k) {
            std::string line;
            char num[32];
            for (int r = 0; r < size; ++r) {
                std::snprintf(num, sizeof num, " %.3f", seconds_per_rank[size_t(r) * 3 + size_t(k)]);
                line += num;
            }
            std::fprintf(stderr, "  %s seconds by rank 0..%d:%s\n", what[k], size - 1, line.c_str());
        }
    }
    MPI_Finalize();
    return failed ? 1 : 0;
}

#endif

}  // namespace ibvr::cli
