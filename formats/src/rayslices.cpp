// formats/src/rayslices.cpp: the ray-slice set directory's views.json (formats/RAYSLICES.md) and
// the view-set views.json. Safe for untrusted input: size-capped before reading, nesting-capped
// while parsing, every name checked so it cannot leave the directory.
#include "asset_layout.h"
#include "bytes.h"
#include "json_util.h"

#include <ibvr/formats/file_write.h>
#include <ibvr/formats/rayslices.h>

#include <cstdio>

#include <cmath>
#include <set>

namespace ibvr::formats {
namespace {

constexpr const char* kRaySliceFormat = "ibvr-rayslices";
constexpr const char* kViewSetFormat = "ibvr-views";
constexpr int kRaySliceVersion = 1;

std::string joinPath(const std::string& dir, const std::string& file) {
    if (dir.empty()) return file;
    return dir.back() == '/' ? dir + file : dir + "/" + file;
}

std::string num(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// Returns "" or "field '...': problem" for one view of a set.
std::string validateView(const RaySliceSetView& v, const std::string& field, const RaySliceLimits& limits,
                         std::set<std::string>* files) {
    AssetLimits alim;
    alim.max_view_pixels = limits.max_image_pixels;
    if (std::string e = detail::validateCamera(v.camera, alim, field); !e.empty()) return e;
    if (v.slices.empty()) return "field '" + field + ".slices': no slices";
    if (v.slices.size() > limits.max_slices_per_view)
        return "field '" + field + ".slices': " + std::to_string(v.slices.size()) + " slices exceed limit " +
               std::to_string(limits.max_slices_per_view);
    for (size_t k = 0; k < v.slices.size(); ++k) {
        const SliceRecord& s = v.slices[k];
        const std::string f = field + ".slices[" + std::to_string(k) + "]";
        if (!std::isfinite(s.depth)) return "field '" + f + ".depth': not finite";
        if (!v.camera.isOrtho() && s.depth < 0.0)
            return "field '" + f + ".depth': " + num(s.depth) + " is behind the eye of a perspective camera";
        if (k > 0 && !(s.depth > v.slices[k - 1].depth))
            return "field '" + f + ".depth': " + num(s.depth) + " is not greater than the previous depth " +
                   num(v.slices[k - 1].depth) + " (depths must increase strictly)";
        if (!isSafeRelativePngName(s.file))
            return "field '" + f + ".file': \"" + s.file.substr(0, 200) +
                   "\" is not a relative .png name inside the directory (components of [A-Za-z0-9._-], no '..', "
                   "no leading '/')";
        if (!files->insert(s.file).second) return "field '" + f + ".file': \"" + s.file + "\" is used twice";
        if (s.front.empty() != v.slices[0].front.empty())
            return "field '" + f + ".front': " + (s.front.empty() ? "missing" : "given") + ", but " +
                   (s.front.empty() ? "given" : "missing") + " for slice 0 (all slices of a view have one or none)";
        if (s.front.empty()) continue;
        if (!isSafeRelativePngName(s.front))
            return "field '" + f + ".front': \"" + s.front.substr(0, 200) +
                   "\" is not a relative .png name inside the directory (components of [A-Za-z0-9._-], no '..', "
                   "no leading '/')";
        if (!files->insert(s.front).second) return "field '" + f + ".front': \"" + s.front + "\" is used twice";
    }
    if (!v.content_depth.empty()) {
        if (v.slices.empty() || v.slices[0].front.empty())
            return "field '" + field + ".content_depth': given, but the view has no front slices (it comes from them)";
        if (!isSafeRelativePngName(v.content_depth))
            return "field '" + field + ".content_depth': \"" + v.content_depth.substr(0, 200) +
                   "\" is not a relative .png name inside the directory (components of [A-Za-z0-9._-], no '..', "
                   "no leading '/')";
        if (!files->insert(v.content_depth).second)
            return "field '" + field + ".content_depth': \"" + v.content_depth + "\" is used twice";
    }
    return {};
}

std::string validateSet(const RaySliceSet& set, const RaySliceLimits& limits) {
    if (set.views.empty()) return "field 'views': no views";
    if (set.views.size() > limits.max_views)
        return "field 'views': " + std::to_string(set.views.size()) + " views exceed limit " +
               std::to_string(limits.max_views);
    std::set<std::string> files;
    for (size_t i = 0; i < set.views.size(); ++i)
        if (std::string e = validateView(set.views[i], "views[" + std::to_string(i) + "]", limits, &files); !e.empty())
            return e;
    return {};
}

}  // namespace

bool isSafeRelativePngName(const std::string& file) {
    if (file.empty() || file.size() > 1024 || file.front() == '/') return false;
    size_t start = 0;
    while (true) {
        size_t slash = file.find('/', start);
        std::string comp = file.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
        if (comp.empty() || comp == "." || comp == "..") return false;
        for (char c : comp) {
            const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
                            c == '_' || c == '-';
            if (!ok) return false;
        }
        if (slash == std::string::npos) break;
        start = slash + 1;
    }
    if (file.size() < 5) return false;  // at least "x.png"
    std::string ext = file.substr(file.size() - 4);
    for (char& c : ext) c = char(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    return ext == ".png" && file[file.size() - 5] != '/';
}

Status parseRaySliceSetJson(const std::string& text, const std::string& name, RaySliceSet* out,
                            const RaySliceLimits& limits) {
    if (text.size() > limits.max_json_bytes)
        return Status::error(name + ": " + std::to_string(text.size()) + " bytes exceed limit " +
                             std::to_string(limits.max_json_bytes));
    nlohmann::json doc;
    std::string error;
    if (!detail::parseJsonGuarded(text, &doc, &error)) return Status::error(name + ": " + error);
    auto fail = [&](const std::string& what) { return Status::error(name + ": " + what); };
    if (!doc.is_object()) return fail("field '(top level)': not an object");
    auto fmt = doc.find("format");
    if (fmt == doc.end() || !fmt->is_string() || fmt->get<std::string>() != kRaySliceFormat)
        return fail(std::string("field 'format': missing or not \"") + kRaySliceFormat + "\"");
    auto ver = doc.find("version");
    if (ver == doc.end() || !ver->is_number_integer()) return fail("field 'version': missing or not an integer");
    if (ver->get<int64_t>() != kRaySliceVersion)
        return fail("field 'version': " + ver->dump() + " is not supported (this reader reads version " +
                    std::to_string(kRaySliceVersion) + ")");
    RaySliceSet set;
    if (auto meta = doc.find("metadata"); meta != doc.end()) {
        if (!meta->is_object()) return fail("field 'metadata': not an object");
        set.metadata_json = meta->dump();
    }
    auto views = doc.find("views");
    if (views == doc.end()) return fail("field 'views': missing");
    if (!views->is_array()) return fail("field 'views': not a list");
    if (views->size() > limits.max_views)
        return fail("field 'views': " + std::to_string(views->size()) + " views exceed limit " +
                    std::to_string(limits.max_views));
    set.views.resize(views->size());
    for (size_t i = 0; i < views->size(); ++i) {
        const nlohmann::json& v = (*views)[i];
        const std::string f = "views[" + std::to_string(i) + "]";
        RaySliceSetView& dst = set.views[i];
        if (std::string e = detail::cameraFromJsonObject(v, f, limits.max_image_pixels, &dst.camera); !e.empty())
            return fail(e);
        auto slices = v.find("slices");
        if (slices == v.end()) return fail("field '" + f + ".slices': missing");
        if (!slices->is_array()) return fail("field '" + f + ".slices': not a list");
        if (slices->size() > limits.max_slices_per_view)
            return fail("field '" + f + ".slices': " + std::to_string(slices->size()) + " slices exceed limit " +
                        std::to_string(limits.max_slices_per_view));
        dst.slices.resize(slices->size());
        for (size_t k = 0; k < slices->size(); ++k) {
            const nlohmann::json& s = (*slices)[k];
            const std::string sf = f + ".slices[" + std::to_string(k) + "]";
            if (!s.is_object()) return fail("field '" + sf + "': not an object");
            auto depth = s.find("depth");
            if (depth == s.end()) return fail("field '" + sf + ".depth': missing");
            if (!depth->is_number()) return fail("field '" + sf + ".depth': not a number");
            auto file = s.find("file");
            if (file == s.end()) return fail("field '" + sf + ".file': missing");
            if (!file->is_string()) return fail("field '" + sf + ".file': not a string");
            dst.slices[k].depth = depth->get<double>();
            dst.slices[k].file = file->get<std::string>();
            if (auto front = s.find("front"); front != s.end()) {
                if (!front->is_string()) return fail("field '" + sf + ".front': not a string");
                dst.slices[k].front = front->get<std::string>();
                if (dst.slices[k].front.empty()) return fail("field '" + sf + ".front': empty");
            }
        }
        if (auto cd = v.find("content_depth"); cd != v.end()) {
            if (!cd->is_string()) return fail("field '" + f + ".content_depth': not a string");
            dst.content_depth = cd->get<std::string>();
            if (dst.content_depth.empty()) return fail("field '" + f + ".content_depth': empty");
        }
    }
    if (std::string e = validateSet(set, limits); !e.empty()) return fail(e);
    *out = std::move(set);
    return Status::success();
}

Status readRaySliceSet(const std::string& dir, RaySliceSet* out, const RaySliceLimits& limits) {
    const std::string path = joinPath(dir, "views.json");
    std::vector<uint8_t> bytes;
    if (Status s = readFileCapped(path, limits.max_json_bytes, &bytes); !s.ok()) return s;
    return parseRaySliceSetJson(std::string(bytes.begin(), bytes.end()), path, out, limits);
}

Status rayslicesToJson(const RaySliceSet& set, std::string* out) {
    if (std::string e = validateSet(set, RaySliceLimits{}); !e.empty()) return Status::error("views.json: " + e);
    nlohmann::json doc;
    doc["format"] = kRaySliceFormat;
    doc["version"] = kRaySliceVersion;
    nlohmann::json meta;
    std::string error;
    if (!detail::parseJsonGuarded(set.metadata_json.empty() ? "{}" : set.metadata_json, &meta, &error))
        return Status::error("views.json: field 'metadata': " + error);
    if (!meta.is_object()) return Status::error("views.json: field 'metadata': not a JSON object");
    doc["metadata"] = std::move(meta);
    nlohmann::json views = nlohmann::json::array();
    for (const RaySliceSetView& v : set.views) {
        nlohmann::json j = detail::cameraToJsonObject(v.camera);
        nlohmann::json slices = nlohmann::json::array();
        for (const SliceRecord& s : v.slices) {
            nlohmann::json r{{"depth", s.depth}, {"file", s.file}};
            if (!s.front.empty()) r["front"] = s.front;
            slices.push_back(std::move(r));
        }
        j["slices"] = std::move(slices);
        if (!v.content_depth.empty()) j["content_depth"] = v.content_depth;
        views.push_back(std::move(j));
    }
    doc["views"] = std::move(views);
    *out = doc.dump(2) + "\n";
    return Status::success();
}

Status writeRaySliceSetJson(const std::string& dir, const RaySliceSet& set) {
    const std::string path = joinPath(dir, "views.json");
    std::string text;
    if (std::string e = validateSet(set, RaySliceLimits{}); !e.empty()) return Status::error(path + ": " + e);
    if (Status s = rayslicesToJson(set, &text); !s.ok()) return Status::error(path + ": " + s.message);
    return writeFileAtomic(path, text.data(), text.size());
}

Status readSliceImage(const std::string& dir, const RaySliceSet& set, size_t view, size_t slice, ImageRGBA* out,
                      const RaySliceLimits& limits) {
    const size_t count = view < set.views.size() ? set.views[view].slices.size() : 0;
    const bool front = slice >= count && count > 0 && !set.views[view].slices[0].front.empty();
    if (view >= set.views.size() || slice >= (front ? 2 * count : count))
        return Status::error(joinPath(dir, "views.json") + ": no slice " + std::to_string(slice) + " in view " +
                             std::to_string(view));
    const RaySliceSetView& v = set.views[view];
    const size_t k = front ? slice - count : slice;
    const std::string& file = front ? v.slices[k].front : v.slices[k].file;
    const std::string field =
        "views[" + std::to_string(view) + "].slices[" + std::to_string(k) + "]." + (front ? "front" : "file");
    if (!isSafeRelativePngName(file))
        return Status::error(joinPath(dir, "views.json") + ": field '" + field + "': not a safe relative .png name");
    const std::string path = joinPath(dir, file);
    ImageRGBA img;
    if (Status s = readPngRGBA(path, &img, limits); !s.ok()) return s;
    if (img.width != v.camera.width || img.height != v.camera.height)
        return Status::error(path + ": image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                             ", but its view's camera (" + field + ") is " + std::to_string(v.camera.width) + "x" +
                             std::to_string(v.camera.height));
    *out = std::move(img);
    return Status::success();
}

std::string viewSetToJson(std::span<const Camera> cameras, const std::vector<std::string>& files) {
    nlohmann::json views = nlohmann::json::array();
    for (size_t i = 0; i < cameras.size(); ++i) {
        nlohmann::json j = detail::cameraToJsonObject(cameras[i]);
        if (i < files.size()) j["file"] = files[i];
        views.push_back(std::move(j));
    }
    nlohmann::json doc;
    doc["format"] = kViewSetFormat;
    doc["version"] = kRaySliceVersion;
    doc["views"] = std::move(views);
    return doc.dump(2) + "\n";
}

Status writeViewSetJson(const std::string& dir, std::span<const Camera> cameras,
                        const std::vector<std::string>& files) {
    const std::string path = joinPath(dir, "views.json");
    if (!files.empty() && files.size() != cameras.size())
        return Status::error(path + ": " + std::to_string(files.size()) + " file names for " +
                             std::to_string(cameras.size()) + " cameras");
    for (size_t i = 0; i < files.size(); ++i)
        if (!isSafeRelativePngName(files[i]))
            return Status::error(path + ": field 'views[" + std::to_string(i) + "].file': \"" + files[i] +
                                 "\" is not a safe relative .png name");
    const AssetLimits limits;
    for (size_t i = 0; i < cameras.size(); ++i)
        if (std::string e = detail::validateCamera(cameras[i], limits, "views[" + std::to_string(i) + "]"); !e.empty())
            return Status::error(path + ": " + e);
    const std::string text = viewSetToJson(cameras, files);
    return writeFileAtomic(path, text.data(), text.size());
}

namespace {

// "view_NNNN" followed by `rest` formatted with `n` (at most one %zu or %s in it).
template <typename T>
std::string viewName(size_t view, const char* rest, T n) {
    char tail[48];
    std::snprintf(tail, sizeof tail, rest, n);
    char name[64];
    std::snprintf(name, sizeof name, "view_%04zu%s", view, tail);
    return name;
}

}  // namespace

std::string sliceFileName(size_t view, size_t slice) { return viewName(view, "/slice_%03zu.png", slice); }
std::string frontSliceFileName(size_t view, size_t slice) { return viewName(view, "/front_%03zu.png", slice); }
std::string contentDepthFileName(size_t view) { return viewName(view, "%s", "/content_depth.png"); }
std::string viewFileName(size_t view, const char* ext) { return viewName(view, ".%s", ext); }
std::string keyViewDepthFileName(size_t view) { return viewName(view, "%s", "_depth.png"); }

}  // namespace ibvr::formats
