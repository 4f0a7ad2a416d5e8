// baker/cli/interrupt.h: SIGINT and SIGTERM as a clean exit. main() blocks both before any thread
// starts and a dedicated thread waits for them; on one it halts atomic writes (no temporary is left
// and nothing more is renamed into place, formats/file_io.h), removes what the running command
// registered as not to survive an interruption, prints one line and exits 128 + signal number.
// The command's own threads are never interrupted mid-write: they simply stop existing.
#pragma once

#include <string>
#include <system_error>
#include <vector>

namespace ibvr::cli {

// Blocks SIGINT/SIGTERM in the calling thread (and so in every thread started later) and starts
// the thread that handles them. Call once, first thing in main().
void installInterruptHandler();

// True from the moment SIGINT/SIGTERM arrived: the interrupt thread is cleaning up and will end
// the process. Errors that follow from the halt ("not written: interrupted") are not reported.
bool interruptPending();
// Waits for the interrupt thread to end the process (call when interruptPending()).
[[noreturn]] void awaitInterruptExit();

// What the line printed on an interruption says after "ibvr-bake: interrupted by SIG...; " (e.g.
// "complete views kept in DIR; run again with --resume to continue"). Default: that no partial
// output or temporary file is left.
void setInterruptNote(const std::string& note);

// What a command wrote that a failed or interrupted run must not leave behind: files (registered
// before they are written, so an interruption between the rename and the registration cannot miss
// one) and directories it created (removed when empty). On destruction, unless keep() was called,
// everything registered is removed; an interruption removes it too. Thread-safe.
class OutputCleanup {
public:
    OutputCleanup();
    ~OutputCleanup();
    OutputCleanup(const OutputCleanup&) = delete;
    OutputCleanup& operator=(const OutputCleanup&) = delete;

    // A file (or an empty directory) about to be written or created; removed newest first.
    void addFile(const std::string& path);
    // create_directories, registering each directory it creates (not those that existed).
    void createDirectories(const std::string& path, std::error_code& ec);
    // From now on neither the destructor nor an interruption removes anything.
    void keep();

    // Removes what is registered (files, then directories deepest first, only when empty).
    void removeAll();

private:
    std::vector<std::string> m_files, m_dirs;
    bool m_kept = false;
};

}  // namespace ibvr::cli
