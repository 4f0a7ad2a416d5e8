// ibvr/formats/status.h: the result of every ibvr C++ operation that can fail.
#pragma once

#include <string>

namespace ibvr::formats {

// ok(), or a one-line message that names the file (or object), the field and the problem.
// Library messages name a caller's parameter by its name in the params struct ("slices", "views",
// "clip"), never by a command-line flag; `param` then says which one, so that a command line can
// say it its own way (ibvr-bake's fail() writes "--slices").
struct Status {
    bool ok_ = true;
    std::string message;
    std::string param;  // the parameter the error is about, when there is one
    // Not a failure of the data: bytes a streaming source has not loaded yet (ByteSource); the
    // same call succeeds once the host has them. Always with ok() false.
    bool pending = false;
    bool ok() const { return ok_; }
    static Status success() { return {}; }
    static Status error(std::string msg) { return {false, std::move(msg), {}}; }
    // An error about parameter `param`; the message must contain the name (as a word followed by
    // ':', ' ' or ')').
    static Status paramError(std::string param, std::string msg) { return {false, std::move(msg), std::move(param)}; }
    static Status notLoaded(std::string msg) { return {false, std::move(msg), {}, true}; }
};

}  // namespace ibvr::formats
