// baker/src/pack/keyview_dir.cpp: reading the keyviews stage's directory into a PackInput (pack.h).
#include <ibvr/baker/pack.h>

#include <ibvr/formats/depth_png.h>
#include <ibvr/formats/file_read.h>

#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

namespace ibvr::baker {

using formats::ImageRGBA;
using nlohmann::json;

Status readKeyViewDir(const std::string& dir, unsigned threads, PackInput* out,
                      const std::function<void(uint64_t, uint64_t)>& progress) {
    std::vector<uint8_t> bytes;
    const std::string views_path = dir + "/views.json";
    if (Status s = formats::readFileCapped(views_path, 64ull << 20, &bytes); !s.ok()) return s;
    if (Status s = formats::camerasFromJson(std::string(bytes.begin(), bytes.end()), views_path, &out->cameras);
        !s.ok())
        return s;
    const std::string meta_path = dir + "/" + formats::kKeyViewsMetadataFile;
    bytes.clear();
    out->keyviews_metadata = "{}";
    struct stat st {};
    if (::stat(meta_path.c_str(), &st) == 0) {
        if (Status s = formats::readFileCapped(meta_path, 16ull << 20, &bytes); !s.ok()) return s;
        json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
        if (j.is_discarded() || !j.is_object()) return Status::error(meta_path + ": not a JSON object");
        out->keyviews_metadata = j.dump();
    }
    const size_t n = out->cameras.size();
    out->key_views.assign(n, {});
    std::vector<Status> errors(n);
    std::atomic<size_t> next{0}, done{0};
    std::mutex progress_mutex;
    // Depth files go with every view or none (keyviews writes them when the slices had fronts).
    const bool with_depth = n > 0 && ::stat((dir + "/" + formats::keyViewDepthFileName(0)).c_str(), &st) == 0;
    auto worker = [&] {
        ImageRGBA img;
        std::vector<float> depth;
        for (;;) {
            const size_t v = next.fetch_add(1);
            if (v >= n) break;
            const std::string path = dir + "/" + formats::viewFileName(v);
            Status s = formats::readPngRGBA(path, &img);
            if (s.ok() && with_depth) {
                s = formats::readDepthPng(dir + "/" + formats::keyViewDepthFileName(v), out->cameras[v].width,
                                          out->cameras[v].height, &depth);
            }
            if (s.ok() && (img.width != out->cameras[v].width || img.height != out->cameras[v].height))
                s = Status::error(path + ": size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                                  " differs from its camera's " + std::to_string(out->cameras[v].width) + "x" +
                                  std::to_string(out->cameras[v].height));
            if (!s.ok()) {
                errors[v] = s;
                continue;
            }
            out->key_views[v] = toKeyViewImage(img, with_depth ? &depth : nullptr);
            const size_t d = done.fetch_add(1) + 1;
            if (progress) {
                std::lock_guard<std::mutex> lock(progress_mutex);
                progress(d, n);
            }
        }
    };
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::min<size_t>(threads, std::max<size_t>(n, 1)); ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    for (const Status& e : errors)
        if (!e.ok()) return e;
    return Status::success();
}

}  // namespace ibvr::baker
