// baker/cli/interrupt.cpp: see interrupt.h. sigwait in an ordinary thread rather than a signal
// handler, so the clean-up may take locks and call the file system like any other code.
#include "interrupt.h"

#include <ibvr/formats/file_write.h>

#include <pthread.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

namespace ibvr::cli {
namespace {

namespace fs = std::filesystem;

// Guards the list of live OutputCleanup objects and their contents. The interrupt thread takes it
// and never gives it back (it ends the process), so no command can register or create anything
// after the clean-up has run.
std::mutex& registryMutex() {
    static std::mutex m;
    return m;
}
std::vector<OutputCleanup*>& registry() {
    static std::vector<OutputCleanup*> r;
    return r;
}

std::atomic<bool> g_pending{false};

std::string& interruptNote() {
    static std::string note;
    return note;
}

sigset_t interruptSignals() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    return set;
}

[[noreturn]] void onInterrupt(int sig) {
    g_pending.store(true);
    formats::haltAtomicWrites();
    registryMutex().lock();  // held until _exit
    for (OutputCleanup* c : registry()) c->removeAll();
    const std::string line = std::string("ibvr-bake: interrupted by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") + "; " +
                             (interruptNote().empty() ? "no partial output or temporary file left" : interruptNote()) +
                             "\n";
    (void)!::write(2, line.data(), line.size());
    ::_exit(128 + sig);
}

}  // namespace

bool interruptPending() { return g_pending.load(); }

void awaitInterruptExit() {
    for (;;) ::pause();
}

void installInterruptHandler() {
    sigset_t set = interruptSignals();
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([set] {
        int sig = 0;
        while (sigwait(&set, &sig) != 0) {
        }
        onInterrupt(sig);
    }).detach();
}

void setInterruptNote(const std::string& note) {
    std::lock_guard<std::mutex> lock(registryMutex());
    interruptNote() = note;
}

OutputCleanup::OutputCleanup() {
    std::lock_guard<std::mutex> lock(registryMutex());
    registry().push_back(this);
}

OutputCleanup::~OutputCleanup() {
    std::lock_guard<std::mutex> lock(registryMutex());
    removeAll();
    auto& r = registry();
    r.erase(std::remove(r.begin(), r.end(), this), r.end());
}

void OutputCleanup::addFile(const std::string& path) {
    std::lock_guard<std::mutex> lock(registryMutex());
    m_files.push_back(path);
}

void OutputCleanup::createDirectories(const std::string& path, std::error_code& ec) {
    std::lock_guard<std::mutex> lock(registryMutex());
    // Outermost missing ancestor first, so removal (deepest first) can take the whole new tree.
    std::vector<std::string> missing;
    for (fs::path p = fs::path(path); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
        missing.push_back(p.string());
        if (p == p.parent_path()) break;
    }
    ec.clear();
    fs::create_directories(path, ec);
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) m_dirs.push_back(*it);
}

void OutputCleanup::keep() {
    std::lock_guard<std::mutex> lock(registryMutex());
    m_kept = true;
}

void OutputCleanup::removeAll() {
    // Called with registryMutex() held.
    if (m_kept) return;
    std::error_code ec;
    // Newest first: a directory registered with addFile goes after the files written into it.
    for (auto it = m_files.rbegin(); it != m_files.rend(); ++it) fs::remove(*it, ec);
    for (auto it = m_dirs.rbegin(); it != m_dirs.rend(); ++it) fs::remove(*it, ec);  // only if empty
    m_files.clear();
    m_dirs.clear();
}

}  // namespace ibvr::cli
