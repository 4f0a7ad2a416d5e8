// ibvr/baker/slice_progress.h: per-view progress records of a slice run (`ibvr-bake slices` and
// `bake --keep-slices`), so that `--resume` can tell a view that is on disk complete and unchanged
// from one that is missing, partial, corrupted or from a run with other parameters
// (formats/RAYSLICES.md §7 describes the records).
//
// The run writes each view's files, then DIR/progress/view_NNNN.json (atomically) naming the run id,
// the view, and every file with its depth, size and XXH64. A resumed run trusts a view only when its
// record has the same run id and the same files and depths, and every file still has that size and
// checksum and (PNGs) decodes to the camera's size; anything else is rendered again.
#pragma once

#include <ibvr/baker/volume.h>
#include <ibvr/formats/rayslices.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::baker {

// The run id: XXH64 of a text naming everything that determines the run's bytes, as 16 hex digits.
std::string sliceRunId(const std::string& parameters_text);

// What the run id records of the input volume: the file's size and modification time and what its
// header says (dims, spacing, origin, type, value range). Editing the volume file changes it.
std::string volumeFingerprint(const std::string& path, const VolumeInfo& info);

struct SliceFileEntry {
    std::string file;   // relative to the run's directory
    double depth = 0;   // the slice's depth (0 for side files such as .npy)
    uint64_t bytes = 0;
    uint64_t xxh64 = 0;
};

// An entry for `data` as just written to `file`.
SliceFileEntry describeSliceFile(const std::string& file, double depth, const std::vector<uint8_t>& data);

class SliceProgress {
public:
    SliceProgress(std::string dir, std::string run_id) : m_dir(std::move(dir)), m_run(std::move(run_id)) {}

    const std::string& runId() const { return m_run; }
    std::string recordDir() const { return m_dir + "/progress"; }
    std::string recordPath(size_t view) const;

    // True when view `view` may be trusted: its record has this run id and exactly the files and
    // depths `expected` names (file and depth; sizes and checksums come from the record), and each
    // file on disk has the recorded size and XXH64; PNGs also decode to width x height. On success
    // `images` (when given) receives the decoded PNGs in order. Otherwise `why` says what failed.
    bool check(size_t view, const std::vector<SliceFileEntry>& expected, uint32_t width, uint32_t height,
               std::string* why, std::vector<formats::ImageRGBA>* images = nullptr) const;

    // Writes view `view`'s record (atomically), after its files are in place.
    formats::Status record(size_t view, const std::vector<SliceFileEntry>& files) const;

private:
    std::string m_dir, m_run;
};

} // namespace ibvr::baker
