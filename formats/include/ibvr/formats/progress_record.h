// ibvr/formats/progress_record.h: the per-view progress record of a slice run (formats/RAYSLICES.md
// §7): DIR/progress/view_NNNN.json names the run id, the view, and every file the view wrote with
// its depth, size and XXH64, so that a resumed run can trust a view on disk or render it again.
// The parser is safe for untrusted input (size-capped, nesting-capped, every field checked).
#pragma once

#include <ibvr/formats/status.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

constexpr uint64_t kMaxProgressRecordBytes = 4u << 20;  // 1024 slices + side files of short names

struct ProgressFile {
    std::string file;  // relative to the run's directory
    double depth = 0;  // the slice's depth (0 for side files such as content_depth.png, .npy)
    uint64_t bytes = 0;
    uint64_t xxh64 = 0;
};

struct ProgressRecord {
    std::string run;  // the run id: 16 hex digits
    uint64_t view = 0;
    std::vector<ProgressFile> files;
};

// An entry for `data` as just written to `file`.
ProgressFile describeProgressFile(const std::string& file, double depth, const std::vector<uint8_t>& data);
// The record's text (one line of JSON and a newline; deterministic).
std::string encodeProgressRecord(const ProgressRecord& record);
// Parses a record; `name` (its file) prefixes messages ("<name>: not a progress record", ...).
Status parseProgressRecord(const std::string& text, const std::string& name, ProgressRecord* out);
// "DIR/progress" and "DIR/progress/view_NNNN.json".
std::string progressDir(const std::string& dir);
std::string progressRecordPath(const std::string& dir, size_t view);
// The run id: XXH64 of a text naming everything that determines the run's bytes, as 16 hex digits.
std::string progressRunId(const std::string& parameters_text);

}  // namespace ibvr::formats
