// baker/src/tf/transfer_function.cpp: transfer-function evaluation (ParaView piecewise-function
// semantics), the ParaView preset and peers' text parsers, JSON output, and the built-in presets.
#include <ibvr/baker/transfer_function.h>

#include "../volume/volume_text.h"

#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <algorithm>
#include <cmath>
#include <limits>

namespace ibvr::baker {

namespace {

constexpr size_t kMaxPoints = 1 << 16;
constexpr uint64_t kMaxTfFileBytes = 16u << 20;
constexpr int kMaxJsonDepth = 64;

// vtkPiecewiseFunction's segment shape: s in [0,1] along the segment from (x1,y1) to (x2,y2), with
// the left point's midpoint and sharpness. Kept line for line with VTK so ParaView presets render
// as in ParaView.
double piecewiseSegment(double s, double y1, double y2, double midpoint, double sharpness) {
    // Midpoints at exactly 0 or 1 would divide by zero; VTK clamps them into the open interval too.
    midpoint = std::clamp(midpoint, 1e-5, 1.0 - 1e-5);
    if (s < midpoint)
        s = 0.5 * s / midpoint;
    else
        s = 0.5 + 0.5 * (s - midpoint) / (1.0 - midpoint);
    if (sharpness > 0.99) return s < 0.5 ? y1 : y2;
    if (sharpness < 0.01) return (1.0 - s) * y1 + s * y2;
    if (s < 0.5)
        s = 0.5 * std::pow(s * 2.0, 1.0 + 10.0 * sharpness);
    else if (s > 0.5)
        s = 1.0 - 0.5 * std::pow((1.0 - s) * 2.0, 1.0 + 10.0 * sharpness);
    const double ss = s * s, sss = ss * s;
    const double h1 = 2 * sss - 3 * ss + 1;
    const double h2 = -2 * sss + 3 * ss;
    const double h3 = sss - 2 * ss + s;
    const double h4 = sss - ss;
    const double t = (1.0 - sharpness) * (y2 - y1);
    double v = h1 * y1 + h2 * y2 + h3 * t + h4 * t;
    return std::clamp(v, std::min(y1, y2), std::max(y1, y2));
}

// Index of the first point with x > value (points sorted by x).
template <typename P>
size_t upperIndex(const std::vector<P>& pts, double value) {
    return size_t(std::upper_bound(pts.begin(), pts.end(), value, [](double v, const P& p) { return v < p.x; }) -
                  pts.begin());
}

}  // namespace

double correctedOpacity(double a, double step, double ref) {
    if (!(a > 0)) return 0.0;
    if (a >= 1) return 1.0;
    return 1.0 - std::pow(1.0 - a, step / ref);
}

double TransferFunction::evaluateOpacity(double value) const {
    if (opacity.empty() || std::isnan(value)) return 0.0;
    size_t i = upperIndex(opacity, value);
    if (i == 0) return opacity.front().a;
    if (i == opacity.size()) return opacity.back().a;
    const OpacityPoint& p = opacity[i - 1];
    const OpacityPoint& q = opacity[i];
    const double w = q.x - p.x;
    if (!(w > 0)) return q.a;
    return piecewiseSegment((value - p.x) / w, p.a, q.a, p.midpoint, p.sharpness);
}

void TransferFunction::evaluate(double value, float rgba[4]) const {
    rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0.f;
    if (std::isnan(value)) return;
    if (!color.empty()) {
        size_t i = upperIndex(color, value);
        if (i == 0 || i == color.size()) {
            const ColorPoint& c = i == 0 ? color.front() : color.back();
            rgba[0] = float(c.r), rgba[1] = float(c.g), rgba[2] = float(c.b);
        } else {
            const ColorPoint& p = color[i - 1];
            const ColorPoint& q = color[i];
            const double w = q.x - p.x;
            const double t = w > 0 ? (value - p.x) / w : 1.0;
            rgba[0] = float(p.r + t * (q.r - p.r));
            rgba[1] = float(p.g + t * (q.g - p.g));
            rgba[2] = float(p.b + t * (q.b - p.b));
        }
    }
    rgba[3] = float(evaluateOpacity(value));
}

double TransferFunction::lowestVisibleValue(double threshold) const {
    if (opacity.empty()) return std::numeric_limits<double>::quiet_NaN();
    if (opacity.front().a > threshold) return opacity.front().x;
    for (size_t i = 0; i + 1 < opacity.size(); ++i) {
        const OpacityPoint& p = opacity[i];
        const OpacityPoint& q = opacity[i + 1];
        if (std::max(p.a, q.a) <= threshold) continue;
        const double w = q.x - p.x;
        if (!(w > 0)) return q.x;  // a jump at q.x
        // The segment shape is monotone between its ends for every midpoint/sharpness, but a step
        // (sharpness ~1) is discontinuous: scan coarsely, then bisect the first bracket.
        const int kScan = 256;
        double lo = 0.0;
        for (int k = 1; k <= kScan; ++k) {
            double s = double(k) / kScan;
            if (piecewiseSegment(s, p.a, q.a, p.midpoint, p.sharpness) > threshold) {
                double hi = s;
                for (int it = 0; it < 60; ++it) {
                    double mid = 0.5 * (lo + hi);
                    if (piecewiseSegment(mid, p.a, q.a, p.midpoint, p.sharpness) > threshold)
                        hi = mid;
                    else
                        lo = mid;
                }
                return p.x + hi * w;
            }
            lo = s;
        }
    }
    return std::numeric_limits<double>::quiet_NaN();
}

std::string TransferFunction::toJson() const {
    nlohmann::ordered_json entry;
    entry["Name"] = name;
    entry["ColorSpace"] = "RGB";
    nlohmann::json rgb = nlohmann::json::array(), pts = nlohmann::json::array();
    for (const ColorPoint& c : color) {
        rgb.push_back(c.x);
        rgb.push_back(c.r);
        rgb.push_back(c.g);
        rgb.push_back(c.b);
    }
    for (const OpacityPoint& o : opacity) {
        pts.push_back(o.x);
        pts.push_back(o.a);
        pts.push_back(o.midpoint);
        pts.push_back(o.sharpness);
    }
    entry["RGBPoints"] = rgb;
    entry["Points"] = pts;
    entry["ScalarOpacityUnitDistance"] = unit_distance;
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    list.push_back(entry);
    return list.dump(2) + "\n";
}

namespace {

Status err(const std::string& name, const std::string& field, const std::string& problem) {
    return Status::error(name + ": " + field + ": " + problem);
}

// Nesting depth of JSON text (brackets outside strings), so hostile input cannot drive a recursive
// consumer into a stack overflow.
int jsonDepth(const std::string& text) {
    int depth = 0, max_depth = 0;
    bool in_string = false, escape = false;
    for (char c : text) {
        if (in_string) {
            if (escape)
                escape = false;
            else if (c == '\\')
                escape = true;
            else if (c == '"')
                in_string = false;
            continue;
        }
        if (c == '"')
            in_string = true;
        else if (c == '[' || c == '{')
            max_depth = std::max(max_depth, ++depth);
        else if (c == ']' || c == '}')
            --depth;
    }
    return max_depth;
}

Status checkUnit(double v, const std::string& name, const std::string& field, size_t index, const char* what) {
    if (!(v >= 0.0 && v <= 1.0))
        return err(name, field,
                   std::string("point ") + std::to_string(index) + ": " + what + " " + std::to_string(v) +
                       " is outside [0, 1]");
    return Status::success();
}

Status numberArray(const nlohmann::json& obj, const char* key, size_t group, const std::string& name,
                   std::vector<double>* out) {
    auto it = obj.find(key);
    if (it == obj.end()) return err(name, key, "missing");
    if (!it->is_array()) return err(name, key, "not an array");
    if (it->size() > kMaxPoints * group) return err(name, key, "more than " + std::to_string(kMaxPoints) + " points");
    if (it->empty() || it->size() % group != 0)
        return err(name, key,
                   std::to_string(it->size()) + " numbers; expected a non-empty multiple of " + std::to_string(group));
    out->clear();
    for (size_t i = 0; i < it->size(); ++i) {
        const nlohmann::json& v = (*it)[i];
        if (!v.is_number()) return err(name, key, "element " + std::to_string(i) + " is not a number");
        double d = v.get<double>();
        if (!std::isfinite(d)) return err(name, key, "element " + std::to_string(i) + " is not finite");
        out->push_back(d);
    }
    return Status::success();
}

// Points of 4 numbers each (x and three values in [0, 1], named `names`), sorted by x.
template <class Point>
Status readPoints(const std::vector<double>& v, const std::string& name, const char* field, const char* names[3],
                  std::vector<Point>* out) {
    for (size_t i = 0; i < v.size() / 4; ++i) {
        const Point p{v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]};
        for (int k = 0; k < 3; ++k)
            if (Status s = checkUnit(v[4 * i + 1 + size_t(k)], name, field, i, names[k]); !s.ok()) return s;
        if (i > 0 && p.x < out->back().x)
            return err(name, field, "point " + std::to_string(i) + ": x decreases (points must be sorted by x)");
        out->push_back(p);
    }
    return Status::success();
}

Status parseParaView(const std::string& text, const std::string& name, TransferFunction* out) {
    if (jsonDepth(text) > kMaxJsonDepth)
        return err(name, "JSON", "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        return err(name, "JSON", e.what());
    }
    const nlohmann::json* entry = &doc;
    if (doc.is_array()) {
        if (doc.empty()) return err(name, "preset list", "empty");
        entry = &doc[0];
    }
    if (!entry->is_object()) return err(name, "preset", "not a JSON object (expected a ParaView preset list)");
    TransferFunction tf;
    auto nm = entry->find("Name");
    tf.name = nm != entry->end() && nm->is_string() ? nm->get<std::string>() : name;
    auto cs = entry->find("ColorSpace");
    if (cs != entry->end()) {
        if (!cs->is_string()) return err(name, "ColorSpace", "not a string");
        std::string space = cs->get<std::string>();
        if (detail::toLower(space) != "rgb")
            return err(name, "ColorSpace",
                       detail::quoteForMessage(space) +
                           " is not supported (only \"RGB\": colours are interpolated linearly in RGB)");
    }
    std::vector<double> rgb, pts;
    if (Status s = numberArray(*entry, "RGBPoints", 4, name, &rgb); !s.ok()) return s;
    if (Status s = numberArray(*entry, "Points", 4, name, &pts); !s.ok()) {
        if (entry->find("Points") == entry->end())
            return err(name, "Points", "missing (a colour map without an opacity function cannot render a volume)");
        return s;
    }
    const char* rgb_names[3] = {"red", "green", "blue"};
    if (Status s = readPoints(rgb, name, "RGBPoints", rgb_names, &tf.color); !s.ok()) return s;
    const char* opacity_names[3] = {"opacity", "midpoint", "sharpness"};
    if (Status s = readPoints(pts, name, "Points", opacity_names, &tf.opacity); !s.ok()) return s;
    auto ud = entry->find("ScalarOpacityUnitDistance");
    if (ud != entry->end()) {
        if (!ud->is_number()) return err(name, "ScalarOpacityUnitDistance", "not a number");
        tf.unit_distance = ud->get<double>();
        if (!(tf.unit_distance > 0) || !std::isfinite(tf.unit_distance))
            return err(name, "ScalarOpacityUnitDistance", "must be a positive finite number (world units)");
    } else {
        tf.unit_distance = 1.0;  // vtkVolumeProperty's default
    }
    *out = std::move(tf);
    return Status::success();
}

// The reference renderers' text format: "value r g b alpha" lines, "ref X", '#' comments;
// values strictly increasing, at least two points.
Status parsePeerText(const std::string& text, const std::string& name, TransferFunction* out) {
    TransferFunction tf;
    tf.name = name;
    tf.unit_distance = 0.01;  // tf.py's default --ref
    bool have_ref = false;
    int line_no = 0;
    for (std::string_view line : detail::split(text, "\n", false)) {
        ++line_no;
        size_t hash = line.find('#');
        if (hash != std::string_view::npos) line = line.substr(0, hash);
        line = detail::trim(line);
        if (line.empty()) continue;
        const std::string where = "line " + std::to_string(line_no);
        auto tok = detail::split(line, " \t", true);
        if (tok[0] == "ref") {
            if (have_ref) return err(name, where, "a second \"ref\" line");
            double ref = 0;
            if (tok.size() != 2 || !detail::parseDouble(tok[1], &ref) || !(ref > 0))
                return err(name, where, "expected \"ref X\" with X a positive number (world units)");
            tf.unit_distance = ref;
            have_ref = true;
            continue;
        }
        if (tok.size() != 5)
            return err(name, where, "expected \"value r g b alpha\", got " + detail::quoteForMessage(line));
        double v[5];
        for (int k = 0; k < 5; ++k)
            if (!detail::parseDouble(tok[k], &v[k]))
                return err(name, where, detail::quoteForMessage(tok[k]) + " is not a finite number");
        if (tf.color.size() == kMaxPoints)
            return err(name, where, "more than " + std::to_string(kMaxPoints) + " points");
        const size_t i = tf.color.size();
        const char* what[4] = {"red", "green", "blue", "alpha"};
        for (int k = 0; k < 4; ++k)
            if (Status s = checkUnit(v[k + 1], name, where, i, what[k]); !s.ok()) return s;
        if (!tf.color.empty() && !(v[0] > tf.color.back().x))
            return err(name, where, "values must increase from line to line");
        tf.color.push_back({v[0], v[1], v[2], v[3]});
        tf.opacity.push_back({v[0], v[4]});
    }
    if (tf.color.size() < 2) return err(name, "points", "need at least 2 \"value r g b alpha\" lines");
    *out = std::move(tf);
    return Status::success();
}

// ---- Built-in presets -----------------------------------------------------------------------------

struct PresetPoint {
    double x, r, g, b, a, midpoint, sharpness;
};

TransferFunction fromPoints(const char* name, const std::vector<PresetPoint>& pts, double scale, double offset,
                            double unit_distance) {
    TransferFunction tf;
    tf.name = name;
    tf.unit_distance = unit_distance;
    for (const PresetPoint& p : pts) {
        double x = p.x * scale + offset;
        tf.color.push_back({x, p.r, p.g, p.b});
        tf.opacity.push_back({x, p.a, p.midpoint, p.sharpness});
    }
    return tf;
}

std::string normalisePresetName(const std::string& s) {
    std::string n = detail::toLower(s);
    for (char& c : n)
        if (c == '_' || c == ' ') c = '-';
    return n;
}

// How a preset's point values map to the volume's: Hounsfield units (hounsfieldMapping), fractions
// of the data range (unit distance: the caller's reference step), or the values as they stand.
enum class PresetValues { Hounsfield, DataRange, AsIs };

struct Preset {
    const char* name;
    const char* aliases[2];  // nullptr where unused
    PresetValues values;
    double unit_distance;  // for Hounsfield and AsIs
    std::vector<PresetPoint> points;
};

const std::vector<Preset>& presets() {
    static const std::vector<Preset> kPresets = {
        // VTK's FixedPointVolumeRayCastMapperCT "CT_Skin" (values in HU, unit distance 0.8919).
        {"ct-skin",
         {"skin", nullptr},
         PresetValues::Hounsfield,
         0.8919,
         {{-3024, 0, 0, 0, 0, 0.5, 0},
          {-1000, 0.62, 0.36, 0.18, 0, 0.5, 0},
          {-500, 0.88, 0.60, 0.29, 1.0, 0.33, 0.45},
          {3071, 0.83, 0.66, 1.0, 1.0, 0.5, 0}}},
        // VTK's "CT_Bone".
        {"ct-bone",
         {"bone", nullptr},
         PresetValues::Hounsfield,
         0.8919,
         {{-3024, 0, 0, 0, 0, 0.5, 0},
          {-16, 0.73, 0.25, 0.30, 0, 0.49, 0.61},
          {641, 0.90, 0.82, 0.56, 0.72, 0.5, 0},
          {3071, 1, 1, 1, 0.71, 0.5, 0}}},
        // After Slicer's MR-Default, with its points expressed as fractions of the data range.
        {"mri",
         {"mr", "mr-default"},
         PresetValues::DataRange,
         0,
         {{0.00, 0, 0, 0, 0, 0.5, 0},
          {0.08, 0.17, 0.0, 0.0, 0, 0.5, 0},
          {0.16, 0.40, 0.15, 0.08, 0.05, 0.5, 0},
          {0.47, 0.78, 0.47, 0.29, 0.25, 0.5, 0},
          {0.86, 0.85, 0.84, 0.79, 0.35, 0.5, 0},
          {1.00, 1, 1, 1, 0.5, 0.5, 0}}},
        {"generic",
         {"default", nullptr},
         PresetValues::DataRange,
         0,
         {{0.00, 0.05, 0.05, 0.25, 0, 0.5, 0},
          {0.10, 0.10, 0.20, 0.60, 0, 0.5, 0},
          {0.35, 0.10, 0.70, 0.70, 0.02, 0.5, 0},
          {0.60, 0.90, 0.90, 0.20, 0.10, 0.5, 0},
          {0.80, 1.00, 0.50, 0.10, 0.30, 0.5, 0},
          {1.00, 1.00, 1.00, 1.00, 0.60, 0.5, 0}}},
        // Tuned on demo_volume.h's phantom: one band per structure (skull 60, brain 140, frontal
        // 190, lesions 240), transparent between the bands so partial-volume edges stay invisible.
        // Reference step: one voxel of the 128^3 demo (200 mm / 128).
        {"demo",
         {nullptr, nullptr},
         PresetValues::AsIs,
         1.5625,
         {{0, 0, 0, 0, 0, 0.5, 0},
          {45, 0.95, 0.90, 0.80, 0, 0.5, 0},
          {60, 0.95, 0.90, 0.80, 0.06, 0.5, 0},
          {75, 0.95, 0.90, 0.80, 0, 0.5, 0},
          {125, 0.95, 0.55, 0.55, 0, 0.5, 0},
          {140, 0.95, 0.55, 0.55, 0.008, 0.5, 0},
          {155, 0.95, 0.55, 0.55, 0, 0.5, 0},
          {178, 0.30, 0.60, 1.00, 0, 0.5, 0},
          {190, 0.30, 0.60, 1.00, 0.05, 0.5, 0},
          {202, 0.30, 0.60, 1.00, 0, 0.5, 0},
          {226, 1.00, 0.60, 0.10, 0, 0.5, 0},
          {240, 1.00, 0.60, 0.10, 0.5, 0.5, 0},
          {255, 1.00, 0.80, 0.30, 0.5, 0.5, 0}}},
    };
    return kPresets;
}

bool builtin(const std::string& spec, double vmin, double vmax, double relative_ref, TransferFunction* out) {
    const std::string n = normalisePresetName(spec);
    if (!(vmax > vmin)) {
        // A constant volume: give the range-relative presets a unit-wide range around it.
        vmin -= 0.5;
        vmax += 0.5;
    }
    for (const Preset& p : presets()) {
        const bool named = n == p.name || (p.aliases[0] && n == p.aliases[0]) || (p.aliases[1] && n == p.aliases[1]);
        if (!named) continue;
        double scale = 1, offset = 0, unit = p.unit_distance;
        if (p.values == PresetValues::Hounsfield) hounsfieldMapping(vmin, vmax, &scale, &offset);
        if (p.values == PresetValues::DataRange) scale = vmax - vmin, offset = vmin, unit = relative_ref;
        *out = fromPoints(p.name, p.points, scale, offset, unit);
        return true;
    }
    return false;
}

Status loadImpl(const std::string& spec, double vmin, double vmax, double relative_ref, TransferFunction* out) {
    // A folder is never a TF file: `--tf demo` is the preset even where the working folder holds a
    // folder named demo.
    struct stat st {};
    const bool exists = ::stat(spec.c_str(), &st) == 0 && !S_ISDIR(st.st_mode);
    const bool looks_like_file =
        detail::endsWith(spec, ".json") || detail::endsWith(spec, ".txt") || spec.find('/') != std::string::npos;
    if (!exists && !looks_like_file) {
        if (builtin(spec, vmin, vmax, relative_ref, out)) return Status::success();
        std::string names;
        for (const std::string& n : builtinTransferFunctionNames()) names += (names.empty() ? "" : ", ") + n;
        return Status::paramError("tf", spec + ": tf: neither a file nor a built-in preset (built-ins: " + names + ")");
    }
    std::string text, why;
    if (!detail::readWholeFile(spec, kMaxTfFileBytes, &text, &why))
        return Status::paramError("tf", spec + ": tf: " + why);
    return parseTransferFunction(text, spec, out);
}

}  // namespace

Status parseTransferFunction(const std::string& text, const std::string& name, TransferFunction* out) {
    if (text.size() > kMaxTfFileBytes)
        return err(name, "size", "more than " + std::to_string(kMaxTfFileBytes) + " bytes");
    std::string_view t = detail::trim(text);
    if (!t.empty() && (t.front() == '[' || t.front() == '{')) return parseParaView(text, name, out);
    return parsePeerText(text, name, out);
}

Status loadTransferFunction(const std::string& spec, double value_min, double value_max, TransferFunction* out) {
    return loadImpl(spec, value_min, value_max, 1.0, out);
}

Status loadTransferFunction(const std::string& spec, const VolumeInfo& volume, TransferFunction* out) {
    double ref = std::min({volume.spacing[0], volume.spacing[1], volume.spacing[2]});
    if (!(ref > 0) || !std::isfinite(ref)) ref = 1.0;
    return loadImpl(spec, volume.value_min, volume.value_max, ref, out);
}

std::vector<std::string> builtinTransferFunctionNames() {
    std::vector<std::string> names;
    for (const Preset& p : presets()) names.push_back(p.name);
    return names;
}

void hounsfieldMapping(double vmin, double vmax, double* scale, double* offset) {
    if (vmin < -200) {
        *scale = 1.0, *offset = 0.0;  // already Hounsfield units
    } else if (vmax > 1500) {
        *scale = 1.0, *offset = 1024.0;  // unsigned CT: stored = HU + 1024
    } else {
        // 8-bit (or otherwise rescaled) CT: stretch the HU window [-1024, 3071] over the data range.
        double range = vmax > vmin ? vmax - vmin : 1.0;
        *scale = range / 4095.0;
        *offset = vmin + 1024.0 * *scale;
    }
}

}  // namespace ibvr::baker
