// baker/src/volume/dicom_isolate.cpp: isolated() and childMemoryCap() (dicom_isolate.h), the child
// process the DICOM reader runs GDCM in: shared memory for the result, fork, the address-space cap
// (or, under AddressSanitizer, none), and the parent's reading of how the child ended.
#include "dicom_isolate.h"

#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>

#if defined(__SANITIZE_ADDRESS__)
#define IBVR_DICOM_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define IBVR_DICOM_ASAN 1
#endif
#endif
#ifdef IBVR_DICOM_ASAN
#include <sanitizer/common_interface_defs.h>
#endif

namespace ibvr::baker::detail {

Status isolated(const std::string& file, const char* field, size_t capacity, uint64_t memory_cap,
                const std::function<Status(uint8_t*)>& work,
                const std::function<Status(const uint8_t*, bool ok)>& take) {
    constexpr size_t kMessage = 4096;  // the child's status line, after its output
    const size_t shared_size = capacity + kMessage;
    void* shared = ::mmap(nullptr, shared_size, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (shared == MAP_FAILED) return errorAt(file, field, "out of memory for the decoded data");
    struct Unmap {
        void* p;
        size_t n;
        ~Unmap() { ::munmap(p, n); }
    } unmap{shared, shared_size};
    uint8_t* output = static_cast<uint8_t*>(shared);
    char* message = reinterpret_cast<char*>(output + capacity);
    message[0] = 0;
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {  // no process to spare: do it here
        const Status st = work(output);
        const Status taken = take(output, st.ok());
        return st.ok() ? taken : st;
    }
    if (pid == 0) {
        // A crash here is the parent's error to report, not a crash of the process: no handler
        // (a sanitizer's or a fuzzer's) may report it or write it down as its own.
        for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP}) std::signal(sig, SIG_DFL);
#ifdef IBVR_DICOM_ASAN
        __sanitizer_set_death_callback([] { ::_exit(3); });
        (void)memory_cap;
#else
        struct rlimit rl;
        if (::getrlimit(RLIMIT_AS, &rl) == 0) {
            rl.rlim_cur = std::min<rlim_t>(rl.rlim_max, rlim_t(memory_cap));
            ::setrlimit(RLIMIT_AS, &rl);
        }
#endif
        Status st;
        try {
            st = work(output);
        } catch (...) {
            st = errorAt(file, field, "GDCM ran out of memory (corrupt or hostile lengths)");
        }
        const std::string m = st.ok() ? std::string("K") : "E" + st.message;
        std::memcpy(message, m.data(), std::min(m.size(), kMessage - 1));
        message[std::min(m.size(), kMessage - 1)] = 0;
        ::_exit(0);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFSIGNALED(status))
        return errorAt(
            file, field,
            "GDCM died reading it (signal " + std::to_string(WTERMSIG(status)) + "): corrupt or hostile data");
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || (message[0] != 'K' && message[0] != 'E'))
        return errorAt(file, field, "GDCM's reading process failed (corrupt or hostile data)");
    const bool ok = message[0] == 'K';
    const Status taken = take(output, ok);
    return ok ? taken : Status::error(std::string(message + 1));
}

// The address space a child reading `bytes` of input may use: GDCM's copies of it and room for its
// codecs and tables.
uint64_t childMemoryCap(uint64_t bytes) {
    return std::min<uint64_t>(uint64_t(1) << 46, 4 * bytes + (uint64_t(1) << 30));
}

}  // namespace ibvr::baker::detail
