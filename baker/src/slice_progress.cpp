// baker/src/slice_progress.cpp: per-view progress records for --resume (slice_progress.h).
#include <ibvr/baker/slice_progress.h>

#include <ibvr/formats/file_write.h>

#include <nlohmann/json.hpp>

#include <cinttypes>
#include <cstdio>
#include <sys/stat.h>

namespace ibvr::baker {

using nlohmann::json;
using formats::Status;

namespace {

constexpr const char* kFormat = "ibvr-slice-progress";
constexpr uint64_t kMaxRecordBytes = 4u << 20;  // 1024 slices + side files of short names

std::string hex64(uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
    return buf;
}

bool endsWith(const std::string& s, const char* suffix) {
    const size_t n = std::char_traits<char>::length(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

} // namespace

std::string sliceRunId(const std::string& parameters_text) {
    return hex64(formats::checksumXxh64(parameters_text.data(), parameters_text.size()));
}

std::string volumeFingerprint(const std::string& path, const VolumeInfo& info) {
    struct stat st {};
    json file = nullptr;
    if (::stat(path.c_str(), &st) == 0)
        file = json{{"bytes", uint64_t(st.st_size)},
                    {"mtime_ns", int64_t(st.st_mtim.tv_sec) * 1000000000 + int64_t(st.st_mtim.tv_nsec)}};
    json j{{"file", file},
           {"dims", {info.dims[0], info.dims[1], info.dims[2]}},
           {"spacing", {info.spacing[0], info.spacing[1], info.spacing[2]}},
           {"origin", {info.origin[0], info.origin[1], info.origin[2]}},
           {"type", scalarTypeName(info.source_type)},
           {"value_range", {info.value_min, info.value_max}}};
    return j.dump();
}

SliceFileEntry describeSliceFile(const std::string& file, double depth, const std::vector<uint8_t>& data) {
    return {file, depth, data.size(), formats::checksumXxh64(data.data(), data.size())};
}

std::string SliceProgress::recordPath(size_t view) const {
    char name[32];
    std::snprintf(name, sizeof name, "/view_%04zu.json", view);
    return recordDir() + name;
}

bool SliceProgress::check(size_t view, const std::vector<SliceFileEntry>& expected, uint32_t width, uint32_t height,
                          std::string* why, std::vector<formats::ImageRGBA>* images) const {
    const std::string path = recordPath(view);
    std::vector<uint8_t> bytes;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        *why = "no progress record";
        return false;
    }
    if (Status s = formats::readFileCapped(path, kMaxRecordBytes, &bytes); !s.ok()) {
        *why = s.message;
        return false;
    }
    const json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || j.value("format", "") != kFormat || j.value("version", 0) != 1 ||
        !j.contains("files") || !j["files"].is_array()) {
        *why = path + ": not a progress record";
        return false;
    }
    if (j.value("run", "") != m_run) {
        *why = "recorded by a run with other parameters";
        return false;
    }
    if (!j.contains("view") || !j["view"].is_number_unsigned() || j["view"].get<uint64_t>() != view) {
        *why = path + ": names another view";
        return false;
    }
    const json& files = j["files"];
    if (files.size() != expected.size()) {
        *why = "records " + std::to_string(files.size()) + " files, expected " + std::to_string(expected.size());
        return false;
    }
    if (images) images->clear();
    for (size_t i = 0; i < expected.size(); ++i) {
        const json& f = files[i];
        if (!f.is_object() || !f.contains("file") || !f["file"].is_string() || !f.contains("depth") ||
            !f["depth"].is_number() || !f.contains("bytes") || !f["bytes"].is_number_unsigned() ||
            !f.contains("xxh64") || !f["xxh64"].is_string()) {
            *why = path + ": files[" + std::to_string(i) + "]: malformed";
            return false;
        }
        const SliceFileEntry& e = expected[i];
        if (f["file"].get<std::string>() != e.file || f["depth"].get<double>() != e.depth) {
            *why = e.file + ": recorded with another name or depth";
            return false;
        }
        const uint64_t size = f["bytes"].get<uint64_t>();
        const std::string file_path = m_dir + "/" + e.file;
        std::vector<uint8_t> data;
        if (Status s = formats::readFileCapped(file_path, size, &data); !s.ok()) {
            *why = s.message;
            return false;
        }
        if (data.size() != size) {
            *why = file_path + ": " + std::to_string(data.size()) + " bytes, recorded " + std::to_string(size);
            return false;
        }
        if (hex64(formats::checksumXxh64(data.data(), data.size())) != f["xxh64"].get<std::string>()) {
            *why = file_path + ": checksum differs from its record";
            return false;
        }
        if (endsWith(e.file, ".png")) {
            formats::ImageRGBA img;
            if (Status s = formats::readPngRGBAMemory(data.data(), data.size(), file_path, &img); !s.ok()) {
                *why = s.message;
                return false;
            }
            if (img.width != width || img.height != height) {
                *why = file_path + ": size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                       " differs from its camera's";
                return false;
            }
            if (images) images->push_back(std::move(img));
        }
    }
    return true;
}

Status SliceProgress::record(size_t view, const std::vector<SliceFileEntry>& files) const {
    json list = json::array();
    for (const SliceFileEntry& e : files)
        list.push_back(json{{"file", e.file}, {"depth", e.depth}, {"bytes", e.bytes}, {"xxh64", hex64(e.xxh64)}});
    const std::string text =
        json{{"format", kFormat}, {"version", 1}, {"run", m_run}, {"view", view}, {"files", list}}.dump() + "\n";
    return formats::writeFileAtomic(recordPath(view), text.data(), text.size());
}

} // namespace ibvr::baker
