// tests/common/test_util.cpp: data paths and scratch directories for the test suites.
#include "test_util.h"

#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;

namespace ibvr::test {

std::string dataVolume(const std::string& name) {
    const char* root = std::getenv("IBVR_DATA");
    if (!root || !*root) return {};
    fs::path p = fs::path(root) / "volumes" / name;
    return fs::exists(p) ? p.string() : std::string();
}

std::string peersDir() {
    if (const char* env = std::getenv("IBVR_PEERS"); env && *env) return env;
    const char* data = std::getenv("IBVR_DATA");
    if (!data || !*data) return {};
    const fs::path p = fs::path(data).parent_path() / "peers";
    return fs::is_directory(p) ? p.string() : std::string();
}

std::string makeTempDir(const std::string& tag) {
    static int counter = 0;
    fs::path base = fs::path(IBVR_BINARY_DIR) / "Testing" / "tmp";
    fs::path dir = base / (tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir.string();
}

std::string readFileBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

void writeFileBytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string toolPath(const std::string& name) {
    for (const char* sub : {"baker", "samples/render", "samples/view", "samples/embed", "samples/headless", ""}) {
        fs::path p = fs::path(IBVR_BINARY_DIR) / sub / name;
        if (fs::exists(p)) return p.string();
    }
    return name;
}

bool finishesWithin(double seconds, const std::function<void()>& fn) {
    const pid_t pid = ::fork();
    if (pid < 0) return false;
    if (pid == 0) {
        fn();
        ::_exit(0);
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
        int status = 0;
        const pid_t r = ::waitpid(pid, &status, WNOHANG);
        if (r == pid) return WIFEXITED(status) && WEXITSTATUS(status) == 0;
        if (r < 0 || std::chrono::steady_clock::now() > deadline) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    return false;
}

}  // namespace ibvr::test
