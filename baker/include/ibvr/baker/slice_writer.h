// ibvr/baker/slice_writer.h: writing a ray-slice set (formats/RAYSLICES.md), the one writer behind
// `ibvr-bake slices` and `bake --keep-slices`.
//
// A set is planned first (planSliceSet: every view's camera, depths and file names in the one
// layout view_NNNN/slice_KKK.png, view_NNNN/front_KKK.png, view_NNNN/content_depth.png). Then, view
// by view, writeView encodes the view's images on all threads, writes them atomically without a
// sync each, its box content depth, and last its progress record DIR/progress/view_NNNN.json
// (RAYSLICES.md §7). finish() syncs the file system once and writes DIR/views.json, the mark of a
// complete set. A resumed run asks checkView first: a view whose record has this run's id and whose
// files still have their recorded sizes and XXH64 (and decode to the camera's size) is kept, and
// can hand back its images; anything else is rendered again.
#pragma once

#include <ibvr/baker/volume.h>
#include <ibvr/formats/progress_record.h>
#include <ibvr/formats/rayslices.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace ibvr::baker {

// What each view of a set holds besides its slices.
struct SliceSetLayout {
    bool fronts = true;         // front slices (RAYSLICES.md §2.1)
    bool content_depth = true;  // the box content depth (§2.2); only with fronts
    bool npy = false;           // each slice also as float32 premultiplied RGBA .npy beside its PNG
    int bits = 8;               // PNG bits per channel, 8 or 16
    int png_level = formats::kPngFast;
};

// The set's views.json as it will be written: per view its camera, depths and file names.
formats::RaySliceSet planSliceSet(const std::vector<formats::Camera>& cameras,
                                  const std::vector<std::vector<double>>& depths, const SliceSetLayout& layout,
                                  std::string metadata_json);

// The run id (formats/progress_record.h): XXH64 of a text naming everything the run's bytes depend on.
std::string sliceRunId(const std::string& parameters_text);
// What the run id records of the input volume: the file's size and modification time and what its
// header says (dims, spacing, origin, type, value range). Editing the volume file changes it.
std::string volumeFingerprint(const std::string& path, const VolumeInfo& info);

class SliceSetWriter {
public:
    // `before_write(path)` is called before each file or directory is created (a command registers
    // them for removal on failure). `threads` 0: all cores (never changes the bytes).
    SliceSetWriter(std::string dir, formats::RaySliceSet plan, SliceSetLayout layout, std::string run_id,
                   unsigned threads = 0, std::function<void(const std::string&)> before_write = {});

    // Creates DIR and DIR/progress when they do not exist.
    formats::Status prepare();

    // True when view `view` on disk may be trusted (see above); `why` says what failed otherwise
    // ("no progress record" when there is none). With `slices` (and `fronts`), also the view's
    // images as its PNGs hold them (premultiplied float).
    bool checkView(size_t view, std::string* why, std::vector<formats::ImageRGBA>* slices = nullptr,
                   std::vector<formats::ImageRGBA>* fronts = nullptr) const;

    // Writes view `view`: `slices` (one per depth) and, with layout.fronts, `fronts` (as many).
    formats::Status writeView(size_t view, const std::vector<formats::ImageRGBA>& slices,
                              const std::vector<formats::ImageRGBA>& fronts);

    // Syncs the file system, then writes DIR/views.json.
    formats::Status finish();

    const formats::RaySliceSet& plan() const { return m_plan; }
    const std::string& dir() const { return m_dir; }

private:
    enum class FileKind { Slice, Npy, Front, ContentDepth };
    struct Expected {
        std::string file;
        double depth;
        FileKind kind;
    };
    std::vector<Expected> expectedFiles(size_t view) const;
    formats::Status writeFile(const std::string& name, double depth, const std::vector<uint8_t>& bytes,
                              std::vector<formats::ProgressFile>* written) const;
    formats::Status createDir(const std::string& path) const;

    std::string m_dir;
    formats::RaySliceSet m_plan;
    SliceSetLayout m_layout;
    std::string m_run;
    unsigned m_threads;
    std::function<void(const std::string&)> m_before_write;
};

}  // namespace ibvr::baker
