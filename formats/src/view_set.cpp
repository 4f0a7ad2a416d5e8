// formats/src/view_set.cpp: view-set generation (rings, cone, sphere, hemisphere, camera files) and
// the text forms of camera values. Conventions in view_set.h.
#include <ibvr/formats/view_set.h>

#include <ibvr/formats/rayslices.h>
#include <ibvr/formats/text_parse.h>

#include <sys/stat.h>
#include <algorithm>
#include <cmath>

namespace ibvr::formats {

namespace detail = text;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr uint64_t kMaxCameraFileBytes = 64u << 20;

Status specError(const std::string& spec, const std::string& problem) {
    return Status::paramError("views", "views " + spec + ": " + problem);
}

void boxCentreRadius(const ViewBox& box, double c[3], double* r) {
    const double* lo = box.lo;
    const double* hi = box.hi;
    double r2 = 0;
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (lo[a] + hi[a]);
        double h = 0.5 * (hi[a] - lo[a]);
        r2 += h * h;
    }
    *r = std::sqrt(r2);
    if (!(*r > 0)) *r = 1.0;  // a degenerate box still gets a usable camera
}

// Direction at latitude `lat` and azimuth `az` (radians) in the convention of views.h.
void direction(double lat, double az, double d[3]) {
    d[0] = std::cos(lat) * std::sin(az);
    d[1] = -std::cos(lat) * std::cos(az);
    d[2] = std::sin(lat);
}

Status parseCount(std::string_view text, const std::string& spec, const char* what, int64_t lo, int64_t hi,
                  int64_t* out) {
    if (!detail::parseInt64(text, out) || *out < lo || *out > hi)
        return specError(spec, std::string(what) + " must be an integer in [" + std::to_string(lo) + ", " +
                                   std::to_string(hi) + "], got " + detail::quoteForMessage(text));
    return Status::success();
}

Status parseAngle(std::string_view text, const std::string& spec, const char* what, double lo, double hi, double* out) {
    if (!detail::parseDouble(text, out) || !(*out > lo) || !(*out <= hi))
        return specError(spec, std::string(what) + " must be a number of degrees in (" + std::to_string(int(lo)) +
                                   ", " + std::to_string(int(hi)) + "], got " + detail::quoteForMessage(text));
    return Status::success();
}

Status checkCount(uint64_t n, const std::string& spec) {
    if (n > kMaxViews)
        return specError(spec, std::to_string(n) + " views, more than the limit of " + std::to_string(kMaxViews));
    return Status::success();
}

}  // namespace

double fitDistance(const ViewBox& volume, const ViewSetParams& p) {
    double c[3], r;
    boxCentreRadius(volume, c, &r);
    const double half_v = 0.5 * p.fov_deg * kDeg;
    const double aspect = p.height ? double(p.width) / double(p.height) : 1.0;
    const double half_h = std::atan(std::tan(half_v) * aspect);
    return r / std::sin(std::min(half_v, half_h));
}

Camera viewFromDirection(const double dir[3], const ViewBox& volume, const ViewSetParams& p) {
    double c[3], r;
    boxCentreRadius(volume, c, &r);
    const double dist = fitDistance(volume, p);
    Camera cam;
    for (int a = 0; a < 3; ++a) {
        cam.at[a] = c[a];
        cam.eye[a] = c[a] + dist * dir[a];
    }
    const bool polar = std::hypot(dir[0], dir[1]) < 1e-3;
    cam.up[0] = 0;
    cam.up[1] = polar ? 1 : 0;
    cam.up[2] = polar ? 0 : 1;
    cam.fov_deg = p.fov_deg;
    cam.ortho_height = 0;
    cam.width = p.width;
    cam.height = p.height;
    return cam;
}

Status makeViewSet(const std::string& spec, const ViewBox& volume, const ViewSetParams& params,
                   std::vector<Camera>* out) {
    out->clear();
    if (!(params.fov_deg > 0 && params.fov_deg < 179))
        return Status::paramError("fov_deg",
                                  "fov_deg: must be in (0, 179) degrees, got " + std::to_string(params.fov_deg));
    if (params.width == 0 || params.height == 0)
        return Status::paramError("size", "size: width and height must be positive");
    auto parts = detail::split(spec, ":", false);
    const std::string kind = parts.empty() ? std::string() : detail::toLower(parts[0]);
    std::vector<Camera> cams;
    auto add = [&](const double d[3]) { cams.push_back(viewFromDirection(d, volume, params)); };

    if (kind == "rings") {
        if (parts.size() != 3) return specError(spec, "expected rings:R:STEP");
        int64_t rings = 0;
        double step = 0;
        if (Status s = parseCount(parts[1], spec, "R", 1, kMaxViews, &rings); !s.ok()) return s;
        if (Status s = parseAngle(parts[2], spec, "STEP", 0, 180, &step); !s.ok()) return s;
        const double top = 0.5 * double(rings - 1) * step;
        if (!(top < 90.0))
            return specError(spec, "the outer rings reach latitude " + std::to_string(top) + " (must stay below 90)");
        const int64_t per_ring = std::max<int64_t>(1, std::llround(360.0 / step));
        if (Status s = checkCount(uint64_t(rings) * uint64_t(per_ring), spec); !s.ok()) return s;
        for (int64_t i = 0; i < rings; ++i) {
            const double lat = (double(i) - 0.5 * double(rings - 1)) * step * kDeg;
            for (int64_t j = 0; j < per_ring; ++j) {
                double d[3];
                direction(lat, 2.0 * kPi * double(j) / double(per_ring), d);
                add(d);
            }
        }
    } else if (kind == "cone") {
        if (parts.size() != 3 && parts.size() != 4) return specError(spec, "expected cone:HALF:STEP[:AXIS]");
        double half = 0, step = 0;
        if (Status s = parseAngle(parts[1], spec, "HALF", -1e-300, 180, &half); !s.ok()) return s;
        if (Status s = parseAngle(parts[2], spec, "STEP", 0, 180, &step); !s.ok()) return s;
        double axis[3] = {0, -1, 0};
        if (parts.size() == 4) {
            const std::string a = detail::toLower(parts[3]);
            static const char* kNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
            int found = -1;
            for (int k = 0; k < 6; ++k)
                if (a == kNames[k] || (a.size() == 1 && a[0] == kNames[k][1] && k % 2 == 0)) found = k;
            if (found < 0) return specError(spec, "AXIS must be one of +x, -x, +y, -y, +z, -z");
            axis[0] = axis[1] = axis[2] = 0;
            axis[found / 2] = found % 2 ? -1 : 1;
        }
        // e1: where each ring starts (towards +z, or -y for a z axis); e2 = axis x e1.
        double e1[3] = {0, 0, 1};
        if (axis[2] != 0) e1[1] = -1, e1[2] = 0;
        const double e2[3] = {axis[1] * e1[2] - axis[2] * e1[1], axis[2] * e1[0] - axis[0] * e1[2],
                              axis[0] * e1[1] - axis[1] * e1[0]};
        const int64_t nrings = int64_t(std::floor(half / step + 1e-9));
        uint64_t total = 1;
        std::vector<int64_t> counts;
        for (int64_t k = 1; k <= nrings; ++k) {
            const double alpha = double(k) * step * kDeg;
            counts.push_back(std::max<int64_t>(1, std::llround(360.0 * std::sin(alpha) / step)));
            total += uint64_t(counts.back());
            if (Status s = checkCount(total, spec); !s.ok()) return s;
        }
        add(axis);
        for (int64_t k = 1; k <= nrings; ++k) {
            const double alpha = double(k) * step * kDeg;
            const int64_t n = counts[size_t(k - 1)];
            for (int64_t j = 0; j < n; ++j) {
                const double psi = 2.0 * kPi * double(j) / double(n);
                double d[3];
                for (int c = 0; c < 3; ++c)
                    d[c] =
                        std::cos(alpha) * axis[c] + std::sin(alpha) * (std::cos(psi) * e1[c] + std::sin(psi) * e2[c]);
                add(d);
            }
        }
    } else if (kind == "sphere" || kind == "hemisphere") {
        if (parts.size() != 2) return specError(spec, "expected " + kind + ":N");
        int64_t n = 0;
        if (Status s = parseCount(parts[1], spec, "N", 1, kMaxViews, &n); !s.ok()) return s;
        const double golden = kPi * (3.0 - std::sqrt(5.0));
        for (int64_t i = 0; i < n; ++i) {
            const double z =
                kind == "sphere" ? 1.0 - (2.0 * double(i) + 1.0) / double(n) : 1.0 - (double(i) + 0.5) / double(n);
            double d[3];
            direction(std::asin(std::clamp(z, -1.0, 1.0)), golden * double(i), d);
            add(d);
        }
    } else {
        struct stat st {};
        if (::stat(spec.c_str(), &st) != 0) {
            if (detail::endsWith(spec, ".json"))
                return Status::paramError("views", spec + ": views: camera file is missing");
            return specError(spec,
                             "not a view set (rings:R:STEP, cone:HALF:STEP, sphere:N, hemisphere:N) nor a camera file");
        }
        std::string text, why;
        if (!detail::readWholeFile(spec, kMaxCameraFileBytes, &text, &why))
            return Status::paramError("views", spec + ": views: " + why);
        if (Status s = formats::camerasFromJson(text, spec, &cams); !s.ok()) return s;
        if (cams.empty()) return Status::error(spec + ": cameras: the file lists no cameras");
        if (Status s = checkCount(cams.size(), spec); !s.ok()) return s;
    }
    *out = std::move(cams);
    return Status::success();
}

namespace {

// `n` comma-separated finite numbers ("X,Y,Z", "A,B,C,D"); `form` names them in messages.
Status parseNumbers(const std::string& text, size_t n, const char* form, const char* param, double* out) {
    auto parts = detail::split(text, ",", false);
    if (parts.size() != n)
        return Status::paramError(param, std::string(param) + ": expected " + form + " (" + std::to_string(n) +
                                             " numbers), got " + detail::quoteForMessage(text));
    for (size_t i = 0; i < n; ++i)
        if (!detail::parseDouble(parts[i], &out[i]))
            return Status::paramError(
                param, std::string(param) + ": " + detail::quoteForMessage(parts[i]) + " is not a finite number");
    return Status::success();
}

}  // namespace

Status parseVec3(const std::string& text, const char* param, double out[3]) {
    return parseNumbers(text, 3, "X,Y,Z", param, out);
}

Status parseSize(const std::string& text, uint32_t* w, uint32_t* h, const char* param) {
    const std::string lower = detail::toLower(text);  // split() returns views into it
    auto parts = detail::split(lower, "x", false);
    if (parts.size() != 2)
        return Status::paramError(param, std::string(param) + ": expected WxH, got " + detail::quoteForMessage(text));
    int64_t v[2];
    for (int i = 0; i < 2; ++i)
        if (!detail::parseInt64(parts[i], &v[i]) || v[i] < 1 || v[i] > 16384)
            return Status::paramError(param, std::string(param) + ": " + detail::quoteForMessage(parts[i]) +
                                                 " is not an integer in [1, 16384]");
    *w = uint32_t(v[0]);
    *h = uint32_t(v[1]);
    return Status::success();
}

Status parsePlane(const std::string& text, double out[4], const char* param) {
    if (Status s = parseNumbers(text, 4, "A,B,C,D", param, out); !s.ok()) return s;
    if (out[0] == 0 && out[1] == 0 && out[2] == 0)
        return Status::paramError(param, std::string(param) + ": the normal (A,B,C) is zero");
    return Status::success();
}

}  // namespace ibvr::formats
