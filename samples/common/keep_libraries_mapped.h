// samples/common/keep_libraries_mapped.h: in sanitizer builds, keeps every shared library loaded
// now mapped until the process exits. Call it just before tearing GL down.
//
// Why: eglTerminate (Mesa's libEGL_mesa) unloads the DRI driver and glfwTerminate unloads libGL;
// what those libraries still held in their globals is then unreachable, and LeakSanitizer reports
// it as a leak from "<unknown module>", which no suppression can name (measured on Debian 12's
// Mesa 22.3 llvmpipe: 112 bytes in 2 callocs per EGL process; 5.4 kB in 257 blocks for ibvr-view
// under Xvfb). Kept mapped, that memory stays reachable and is not reported, while every block
// ibvr itself loses still is. Outside sanitizer builds this does nothing.
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define IBVR_SAMPLES_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define IBVR_SAMPLES_ASAN 1
#endif
#endif

#ifdef IBVR_SAMPLES_ASAN
#include <dlfcn.h>
#include <link.h>

#include <string>
#include <vector>
#endif

namespace ibvr::samples {

inline void keepLibrariesMappedForLeakCheck() {
#ifdef IBVR_SAMPLES_ASAN
    std::vector<std::string> names;
    dl_iterate_phdr(
        [](dl_phdr_info* info, size_t, void* user) {
            if (info->dlpi_name && info->dlpi_name[0])
                static_cast<std::vector<std::string>*>(user)->emplace_back(info->dlpi_name);
            return 0;
        },
        &names);
    // Outside the iteration (it holds the loader's lock). RTLD_NOLOAD: only objects already loaded;
    // RTLD_NODELETE: a later dlclose leaves them mapped. The handles are never closed on purpose.
    for (const std::string& name : names) dlopen(name.c_str(), RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE);
#endif
}

}  // namespace ibvr::samples
