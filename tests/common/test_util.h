// tests/common/test_util.h: helpers shared by every test suite (data paths, temporary dirs).
#pragma once
#include <functional>
#include <string>

namespace ibvr::test {

// $IBVR_DATA/volumes/<name>, or "" when IBVR_DATA is unset or the file is missing.
std::string dataVolume(const std::string& name);
// The reference renderers' scripts: $IBVR_PEERS, else the "peers" folder beside $IBVR_DATA; "" when
// neither exists.
std::string peersDir();
// A fresh empty directory under the build tree's Testing/tmp, removed at process exit.
std::string makeTempDir(const std::string& tag);
std::string readFileBytes(const std::string& path);
void writeFileBytes(const std::string& path, const std::string& bytes);
// Path of a built executable (e.g. "ibvr-bake") in the build tree.
std::string toolPath(const std::string& name);
// Runs fn in a forked child and waits at most `seconds` for it: true when it returned in time,
// false when it was still running (then the child is killed) or died. A hang becomes a failure
// with a name instead of a test that never ends.
bool finishesWithin(double seconds, const std::function<void()>& fn);

}  // namespace ibvr::test

// Skips the current test when a shared volume is unavailable, with the reason.
#define IBVR_REQUIRE_VOLUME(var, name)                \
    std::string var = ::ibvr::test::dataVolume(name); \
    if (var.empty()) GTEST_SKIP() << "IBVR_DATA not set or " << name << " missing"
