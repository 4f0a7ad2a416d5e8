// baker/src/slice_progress.cpp: per-view progress records for --resume (slice_progress.h).
#include <ibvr/baker/slice_progress.h>

#include <ibvr/formats/file_write.h>
#include <ibvr/formats/progress_record.h>

#include <nlohmann/json.hpp>

#include <cinttypes>
#include <cstdio>
#include <sys/stat.h>

namespace ibvr::baker {

using nlohmann::json;
using formats::Status;

namespace {

bool endsWith(const std::string& s, const char* suffix) {
    const size_t n = std::char_traits<char>::length(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

} // namespace

std::string sliceRunId(const std::string& parameters_text) { return formats::progressRunId(parameters_text); }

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
    const formats::ProgressFile f = formats::describeProgressFile(file, depth, data);
    return {f.file, f.depth, f.bytes, f.xxh64};
}

std::string SliceProgress::recordPath(size_t view) const { return formats::progressRecordPath(m_dir, view); }

bool SliceProgress::check(size_t view, const std::vector<SliceFileEntry>& expected, uint32_t width, uint32_t height,
                          std::string* why, std::vector<formats::ImageRGBA>* images) const {
    const std::string path = recordPath(view);
    std::vector<uint8_t> bytes;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        *why = "no progress record";
        return false;
    }
    if (Status s = formats::readFileCapped(path, formats::kMaxProgressRecordBytes, &bytes); !s.ok()) {
        *why = s.message;
        return false;
    }
    formats::ProgressRecord rec;
    if (Status s = formats::parseProgressRecord(std::string(bytes.begin(), bytes.end()), path, &rec); !s.ok()) {
        *why = s.message;
        return false;
    }
    if (rec.run != m_run) {
        *why = "recorded by a run with other parameters";
        return false;
    }
    if (rec.view != view) {
        *why = path + ": names another view";
        return false;
    }
    if (rec.files.size() != expected.size()) {
        *why = "records " + std::to_string(rec.files.size()) + " files, expected " + std::to_string(expected.size());
        return false;
    }
    if (images) images->clear();
    for (size_t i = 0; i < expected.size(); ++i) {
        const formats::ProgressFile& f = rec.files[i];
        const SliceFileEntry& e = expected[i];
        if (f.file != e.file || f.depth != e.depth) {
            *why = e.file + ": recorded with another name or depth";
            return false;
        }
        const std::string file_path = m_dir + "/" + e.file;
        std::vector<uint8_t> data;
        if (Status s = formats::readFileCapped(file_path, f.bytes, &data); !s.ok()) {
            *why = s.message;
            return false;
        }
        if (data.size() != f.bytes) {
            *why = file_path + ": " + std::to_string(data.size()) + " bytes, recorded " + std::to_string(f.bytes);
            return false;
        }
        if (formats::checksumXxh64(data.data(), data.size()) != f.xxh64) {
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
    formats::ProgressRecord rec{m_run, view, {}};
    for (const SliceFileEntry& e : files) rec.files.push_back({e.file, e.depth, e.bytes, e.xxh64});
    const std::string text = formats::encodeProgressRecord(rec);
    return formats::writeFileAtomic(recordPath(view), text.data(), text.size());
}

} // namespace ibvr::baker
