// baker/src/common/clock.h: the monotonic clock the stages time themselves with (their reports).
#pragma once

#include <chrono>

namespace ibvr::baker::detail {

inline double seconds() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace ibvr::baker::detail
