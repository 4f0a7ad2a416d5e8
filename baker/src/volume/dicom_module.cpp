// baker/src/volume/dicom_module.cpp: loads the DICOM reader's GDCM part (dicom_gdcm.h) the first
// time it is needed.
#include "dicom_gdcm.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

namespace ibvr::baker::detail {

namespace {

#ifndef IBVR_DICOM_LINKED
constexpr const char* kModuleName = "libibvr_dicom.so";

// The directory of the running program (the build tree's baker/, tests/, bench/, or the install
// tree's bin/).
std::string programDirectory() {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::string() : exe.parent_path().string();
}

// Tries each candidate until one gives this build's table; *tried lists the others and why.
const DicomGdcm* loadModule(std::string* tried) {
    std::vector<std::string> candidates;
    if (const char* env = std::getenv("IBVR_DICOM_MODULE"); env && *env) {
        candidates.push_back(env);
    } else {
        const std::string dir = programDirectory();
        if (!dir.empty()) {
            candidates.push_back(dir + "/../lib/ibvr/" + kModuleName);
            // The install tree's, unless it is the same place (libdir "lib").
            const std::string installed = dir + "/" IBVR_DICOM_INSTALL_RELDIR "/" + kModuleName;
            if (installed != candidates.back()) candidates.push_back(installed);
        }
    }
    const std::string tag = dicomGdcmBuildTag();
    for (const std::string& path : candidates) {
        if (!tried->empty()) *tried += "; ";
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) {
            *tried += path + " (missing)";
            continue;
        }
        void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* why = ::dlerror();
            *tried += path + " (" + (why ? why : "dlopen failed") + ")";
            continue;
        }
        using Entry = const DicomGdcm* (*)(const char*);
        const auto entry = reinterpret_cast<Entry>(::dlsym(handle, "ibvr_dicom_gdcm"));
        const DicomGdcm* table = entry ? entry(tag.c_str()) : nullptr;
        if (table) return table;  // kept loaded for the process's life
        *tried += path + (entry ? " (from another build of ibvr)" : " (not an ibvr DICOM module)");
        ::dlclose(handle);
    }
    if (candidates.empty()) *tried = "no place to look (the running program's path is unknown; set IBVR_DICOM_MODULE)";
    return nullptr;
}
#endif

}  // namespace

Status dicomGdcm(const DicomGdcm** out) {
    static std::once_flag once;
    static const DicomGdcm* table = nullptr;
    static std::string error;
    std::call_once(once, [] {
#ifdef IBVR_DICOM_LINKED
        table = ibvr_dicom_gdcm(dicomGdcmBuildTag().c_str());
        if (!table) error = "the DICOM reader compiled in does not match this build";
#else
        std::string tried;
        table = loadModule(&tried);
        if (!table) error = "DICOM support (GDCM) is not available: its module cannot be loaded: tried " + tried;
#endif
    });
    if (!table) return Status::error(error);
    *out = table;
    return Status::success();
}

}  // namespace ibvr::baker::detail
