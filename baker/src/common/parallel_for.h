// baker/src/common/parallel_for.h: fn(i) for every i in [0, n), on up to `threads` threads (0: all
// cores), the calling thread among them. Each i runs exactly once, in no set order: fn must write
// only what belongs to its i, and then the result does not depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace ibvr::baker::detail {

template <typename F>
void parallelFor(size_t n, unsigned threads, F&& fn) {
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const size_t workers = std::min<size_t>(n, threads ? threads : hw);
    std::atomic<size_t> next{0};
    auto work = [&] {
        for (size_t i; (i = next.fetch_add(1)) < n;) fn(i);
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < workers; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
}

}  // namespace ibvr::baker::detail
