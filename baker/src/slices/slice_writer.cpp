// baker/src/slices/slice_writer.cpp: the ray-slice set writer (slice_writer.h).
#include <ibvr/baker/slice_writer.h>

#include <ibvr/baker/keyviews.h>
#include <ibvr/baker/raycast.h>
#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/file_write.h>

#include "../common/parallel_for.h"

#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <thread>

namespace ibvr::baker {

using formats::ImageRGBA;
using formats::Status;
using nlohmann::json;

using detail::parallelFor;

namespace {

std::string npyName(const std::string& png) { return png.substr(0, png.size() - 4) + ".npy"; }

std::string parentOf(const std::string& file) {
    const size_t slash = file.find_last_of('/');
    return slash == std::string::npos ? std::string() : file.substr(0, slash);
}

}  // namespace

formats::RaySliceSet planSliceSet(const std::vector<formats::Camera>& cameras,
                                  const std::vector<std::vector<double>>& depths, const SliceSetLayout& layout,
                                  std::string metadata_json) {
    formats::RaySliceSet set;
    set.metadata_json = std::move(metadata_json);
    for (size_t v = 0; v < cameras.size(); ++v) {
        formats::RaySliceSetView view;
        view.camera = cameras[v];
        for (size_t k = 0; k < depths[v].size(); ++k)
            view.slices.push_back(
                {depths[v][k], formats::sliceFileName(v, k), layout.fronts ? formats::frontSliceFileName(v, k) : ""});
        if (layout.fronts && layout.content_depth && !depths[v].empty())
            view.content_depth = formats::contentDepthFileName(v);
        set.views.push_back(std::move(view));
    }
    return set;
}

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

SliceSetWriter::SliceSetWriter(std::string dir, formats::RaySliceSet plan, SliceSetLayout layout, std::string run_id,
                               unsigned threads, std::function<void(const std::string&)> before_write)
    : m_dir(std::move(dir)),
      m_plan(std::move(plan)),
      m_layout(layout),
      m_run(std::move(run_id)),
      m_threads(threads),
      m_before_write(std::move(before_write)) {}

Status SliceSetWriter::createDir(const std::string& path) const {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) return Status::success();
    if (m_before_write) m_before_write(path);  // an empty directory: removed like a file on failure
    if (::mkdir(path.c_str(), 0755) != 0 && !std::filesystem::is_directory(path, ec))
        return Status::error(path + ": output: cannot create directory: " + std::strerror(errno));
    return Status::success();
}

Status SliceSetWriter::prepare() {
    if (Status s = createDir(m_dir); !s.ok()) return s;
    return createDir(formats::progressDir(m_dir));
}

std::vector<SliceSetWriter::Expected> SliceSetWriter::expectedFiles(size_t view) const {
    std::vector<Expected> out;
    const formats::RaySliceSetView& v = m_plan.views[view];
    for (const formats::SliceRecord& r : v.slices) {
        out.push_back({r.file, r.depth, FileKind::Slice});
        if (m_layout.npy) out.push_back({npyName(r.file), r.depth, FileKind::Npy});
        if (!r.front.empty()) out.push_back({r.front, r.depth, FileKind::Front});
    }
    if (!v.content_depth.empty()) out.push_back({v.content_depth, 0.0, FileKind::ContentDepth});
    return out;
}

bool SliceSetWriter::checkView(size_t view, std::string* why, std::vector<ImageRGBA>* slices,
                               std::vector<ImageRGBA>* fronts) const {
    const std::string path = formats::progressRecordPath(m_dir, view);
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        *why = "no progress record";
        return false;
    }
    std::vector<uint8_t> bytes;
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
    const std::vector<Expected> expected = expectedFiles(view);
    if (rec.files.size() != expected.size()) {
        *why = "records " + std::to_string(rec.files.size()) + " files, expected " + std::to_string(expected.size());
        return false;
    }
    const formats::Camera& cam = m_plan.views[view].camera;
    if (slices) slices->clear();
    if (fronts) fronts->clear();
    for (size_t i = 0; i < expected.size(); ++i) {
        const formats::ProgressFile& f = rec.files[i];
        const Expected& e = expected[i];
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
        if (e.kind == FileKind::Npy) continue;
        ImageRGBA img;
        if (Status s = formats::readPngRGBAMemory(data.data(), data.size(), file_path, &img); !s.ok()) {
            *why = s.message;
            return false;
        }
        if (img.width != cam.width || img.height != cam.height) {
            *why = file_path + ": size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                   " differs from its camera's";
            return false;
        }
        std::vector<ImageRGBA>* into = e.kind == FileKind::Slice   ? slices
                                       : e.kind == FileKind::Front ? fronts
                                                                   : nullptr;
        if (into) into->push_back(std::move(img));
    }
    return true;
}

Status SliceSetWriter::writeFile(const std::string& name, double depth, const std::vector<uint8_t>& bytes,
                                 std::vector<formats::ProgressFile>* written) const {
    const std::string path = m_dir + "/" + name;
    if (m_before_write) m_before_write(path);
    // No sync per file: finish() syncs the file system once before views.json (SECURITY.md).
    if (Status s = formats::writeFileAtomic(path, bytes.data(), bytes.size(), false); !s.ok()) return s;
    written->push_back(formats::describeProgressFile(name, depth, bytes));
    return Status::success();
}

Status SliceSetWriter::writeView(size_t view, const std::vector<ImageRGBA>& slices,
                                 const std::vector<ImageRGBA>& fronts) {
    const formats::RaySliceSetView& planned = m_plan.views[view];
    const size_t count = planned.slices.size();
    const bool with_fronts = m_layout.fronts;
    if (slices.size() != count || (with_fronts && fronts.size() != count))
        return Status::error(m_dir + ": view " + std::to_string(view) + ": " + std::to_string(slices.size()) +
                             " slices for " + std::to_string(count) + " depths");
    if (count == 0) return Status::success();
    if (Status s = createDir(m_dir + "/" + parentOf(planned.slices[0].file)); !s.ok()) return s;
    // Encoding dominates writing (a bake writes tens of thousands of PNGs): on all threads, then
    // written in order by this one.
    const size_t images = with_fronts ? 2 * count : count;
    std::vector<std::vector<uint8_t>> encoded(images);
    std::vector<Status> status(images);
    parallelFor(images, m_threads, [&](size_t i) {
        status[i] = formats::encodePngRGBA(i < count ? slices[i] : fronts[i - count], m_layout.bits, &encoded[i],
                                           m_layout.png_level);
    });
    std::vector<formats::ProgressFile> written;
    std::vector<uint8_t> bytes;
    for (size_t k = 0; k < count; ++k) {
        const formats::SliceRecord& r = planned.slices[k];
        if (!status[k].ok()) return Status::error(m_dir + "/" + r.file + ": " + status[k].message);
        if (Status s = writeFile(r.file, r.depth, encoded[k], &written); !s.ok()) return s;
        if (m_layout.npy) {
            const std::string npy = m_dir + "/" + npyName(r.file);
            if (m_before_write) m_before_write(npy);
            if (Status s = writeNpy(npy, slices[k]); !s.ok()) return s;
            if (Status s = formats::readFileCapped(npy, uint64_t(1) << 40, &bytes); !s.ok()) return s;
            written.push_back(formats::describeProgressFile(npyName(r.file), r.depth, bytes));
        }
        if (with_fronts) {
            if (!status[count + k].ok()) return Status::error(m_dir + "/" + r.front + ": " + status[count + k].message);
            if (Status s = writeFile(r.front, r.depth, encoded[count + k], &written); !s.ok()) return s;
        }
    }
    if (!planned.content_depth.empty()) {
        // From the alphas the PNGs just written give back, so that keyviews reads it instead of
        // every front slice and gets the same key views.
        std::vector<const ImageRGBA*> all;
        for (const auto& img : slices) all.push_back(&img);
        for (const auto& img : fronts) all.push_back(&img);
        std::vector<double> depths;
        for (const formats::SliceRecord& r : planned.slices) depths.push_back(r.depth);
        std::vector<float> box;
        boxContentDepth(depths, all, m_layout.bits, &box);
        if (Status s = formats::encodeDepthPng(planned.camera.width, planned.camera.height, box, &bytes); !s.ok())
            return Status::error(m_dir + "/" + planned.content_depth + ": " + s.message);
        if (Status s = writeFile(planned.content_depth, 0.0, bytes, &written); !s.ok()) return s;
    }
    const std::string record = formats::progressRecordPath(m_dir, view);
    if (m_before_write) m_before_write(record);
    const std::string text = formats::encodeProgressRecord({m_run, view, std::move(written)});
    return formats::writeFileAtomic(record, text.data(), text.size());
}

Status SliceSetWriter::finish() {
    if (Status s = formats::syncFileSystem(m_dir); !s.ok()) return s;
    if (m_before_write) m_before_write(m_dir + "/views.json");
    return formats::writeRaySliceSetJson(m_dir, m_plan);
}

}  // namespace ibvr::baker
