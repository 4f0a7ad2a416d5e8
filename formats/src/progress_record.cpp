// formats/src/progress_record.cpp: slice-run progress records (progress_record.h).
#include <ibvr/formats/progress_record.h>

#include "json_util.h"

#include <ibvr/formats/file_read.h>

#include <cinttypes>
#include <cstdio>

namespace ibvr::formats {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "ibvr-slice-progress";

std::string hex64(uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
    return buf;
}

bool parseHex64(const std::string& s, uint64_t* out) {
    if (s.size() != 16) return false;
    uint64_t v = 0;
    for (char c : s) {
        int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
        if (d < 0) return false;
        v = v << 4 | uint64_t(d);
    }
    *out = v;
    return true;
}

}  // namespace

ProgressFile describeProgressFile(const std::string& file, double depth, const std::vector<uint8_t>& data) {
    return {file, depth, data.size(), checksumXxh64(data.data(), data.size())};
}

std::string encodeProgressRecord(const ProgressRecord& r) {
    json list = json::array();
    for (const ProgressFile& e : r.files)
        list.push_back(json{{"file", e.file}, {"depth", e.depth}, {"bytes", e.bytes}, {"xxh64", hex64(e.xxh64)}});
    return json{{"format", kFormat}, {"version", 1}, {"run", r.run}, {"view", r.view}, {"files", list}}.dump() + "\n";
}

Status parseProgressRecord(const std::string& text, const std::string& name, ProgressRecord* out) {
    *out = ProgressRecord{};
    if (text.size() > kMaxProgressRecordBytes) return Status::error(name + ": larger than a progress record can be");
    json j;
    std::string why;
    if (!detail::parseJsonGuarded(text, &j, &why) || !j.is_object() || !j.contains("format") ||
        !j["format"].is_string() || j["format"].get<std::string>() != kFormat || !j.contains("version") ||
        !j["version"].is_number_integer() || j["version"].get<int64_t>() != 1 || !j.contains("files") ||
        !j["files"].is_array())
        return Status::error(name + ": not a progress record");
    if (!j.contains("run") || !j["run"].is_string()) return Status::error(name + ": field 'run': not a string");
    out->run = j["run"].get<std::string>();
    if (!j.contains("view") || !j["view"].is_number_unsigned())
        return Status::error(name + ": field 'view': not a view index");
    out->view = j["view"].get<uint64_t>();
    const json& files = j["files"];
    for (size_t i = 0; i < files.size(); ++i) {
        const json& f = files[i];
        ProgressFile e;
        if (!f.is_object() || !f.contains("file") || !f["file"].is_string() || !f.contains("depth") ||
            !f["depth"].is_number() || !f.contains("bytes") || !f["bytes"].is_number_unsigned() ||
            !f.contains("xxh64") || !f["xxh64"].is_string() || !parseHex64(f["xxh64"].get<std::string>(), &e.xxh64))
            return Status::error(name + ": files[" + std::to_string(i) + "]: malformed");
        e.file = f["file"].get<std::string>();
        e.depth = f["depth"].get<double>();
        e.bytes = f["bytes"].get<uint64_t>();
        out->files.push_back(std::move(e));
    }
    return Status::success();
}

std::string progressDir(const std::string& dir) { return dir + "/progress"; }

std::string progressRecordPath(const std::string& dir, size_t view) {
    char name[32];
    std::snprintf(name, sizeof name, "/view_%04zu.json", view);
    return progressDir(dir) + name;
}

std::string progressRunId(const std::string& parameters_text) {
    return hex64(checksumXxh64(parameters_text.data(), parameters_text.size()));
}

}  // namespace ibvr::formats
