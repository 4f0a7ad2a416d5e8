// ibvr/formats/status.h: the result of every ibvr C++ operation that can fail.
#pragma once

#include <string>

namespace ibvr::formats {

// ok(), or a one-line message that names the file (or object), the field and the problem.
struct Status {
    bool ok_ = true;
    std::string message;
    bool ok() const { return ok_; }
    static Status success() { return {}; }
    static Status error(std::string msg) { return {false, std::move(msg)}; }
};

} // namespace ibvr::formats
