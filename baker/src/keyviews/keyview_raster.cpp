// baker/src/keyviews/keyview_raster.cpp: the depth rasteriser of keyviews.h (also used by visibility).
#include <ibvr/baker/keyviews.h>

#include <ibvr/formats/camera_model.h>

#include <algorithm>
#include <cmath>

namespace ibvr::baker {

namespace {

using formats::CameraFrame;

struct ScreenVertex {
    double x, y, z;
};

// Edge function of p against the directed edge a -> b, evaluated in a canonical order of the two
// endpoints so that the reversed edge gives exactly the negated value (watertight shared edges).
inline double edge(const ScreenVertex& a, const ScreenVertex& b, double px, double py) {
    const bool canonical = a.x < b.x || (a.x == b.x && a.y < b.y);
    const ScreenVertex& p0 = canonical ? a : b;
    const ScreenVertex& p1 = canonical ? b : a;
    const double e = (p1.x - p0.x) * (py - p0.y) - (p1.y - p0.y) * (px - p0.x);
    return canonical ? e : -e;
}

// Ties on an edge go to exactly one of the two triangles sharing it (they traverse it in opposite
// directions once both are positively oriented).
inline bool ownsEdge(const ScreenVertex& a, const ScreenVertex& b) {
    const double dy = b.y - a.y, dx = b.x - a.x;
    return dy > 0 || (dy == 0 && dx < 0);
}

void rasterTriangle(ScreenVertex v0, ScreenVertex v1, ScreenVertex v2, bool perspective, uint32_t tri, DepthBuffer* out,
                    bool cap_exit) {
    double area = edge(v0, v1, v2.x, v2.y);
    if (!(area != 0) || !std::isfinite(area)) return;
    if (area < 0) {
        std::swap(v1, v2);
        area = -area;
    }
    const double minx = std::min({v0.x, v1.x, v2.x}), maxx = std::max({v0.x, v1.x, v2.x});
    const double miny = std::min({v0.y, v1.y, v2.y}), maxy = std::max({v0.y, v1.y, v2.y});
    // Pixel i covers centre i + 0.5: the centres inside [min, max] are i in [ceil(min - .5), floor(max - .5)].
    const double w = out->width, h = out->height;
    if (maxx < 0 || maxy < 0 || minx > w || miny > h) return;
    const int64_t i0 = std::max<int64_t>(0, int64_t(std::ceil(minx - 0.5)));
    const int64_t i1 = std::min<int64_t>(int64_t(out->width) - 1, int64_t(std::floor(maxx - 0.5)));
    const int64_t j0 = std::max<int64_t>(0, int64_t(std::ceil(miny - 0.5)));
    const int64_t j1 = std::min<int64_t>(int64_t(out->height) - 1, int64_t(std::floor(maxy - 0.5)));
    const bool own0 = ownsEdge(v1, v2), own1 = ownsEdge(v2, v0), own2 = ownsEdge(v0, v1);
    const double inv_area = 1.0 / area;
    const double q0 = perspective ? 1.0 / v0.z : v0.z, q1 = perspective ? 1.0 / v1.z : v1.z,
                 q2 = perspective ? 1.0 / v2.z : v2.z;
    for (int64_t j = j0; j <= j1; ++j) {
        const double py = double(j) + 0.5;
        for (int64_t i = i0; i <= i1; ++i) {
            const double px = double(i) + 0.5;
            const double w0 = edge(v1, v2, px, py), w1 = edge(v2, v0, px, py), w2 = edge(v0, v1, px, py);
            if (w0 < 0 || w1 < 0 || w2 < 0) continue;
            if ((w0 == 0 && !own0) || (w1 == 0 && !own1) || (w2 == 0 && !own2)) continue;
            const double q = (w0 * q0 + w1 * q1 + w2 * q2) * inv_area;
            const double z = perspective ? 1.0 / q : q;
            const size_t idx = size_t(j) * out->width + size_t(i);
            if (cap_exit) {
                out->cap_exit[idx] = std::min(out->cap_exit[idx], float(z));
            } else if (float(z) < out->depth[idx]) {
                out->depth[idx] = float(z);
                out->triangle[idx] = tri;
            }
        }
    }
}

}  // namespace

// The clip planes, recovered from the caps (each cap face lies in its plane, outward normal toward
// the clipped-away side), merged when equal to 1e-9 of the mesh size.
static std::vector<std::array<double, 4>> capPlanes(const Mesh& mesh) {
    std::vector<std::array<double, 4>> planes;
    const MeshBounds b = meshBounds(mesh);
    const double scale = std::max({b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2], 1e-30});
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (!(mesh.faceFlags(t) & kFaceCap)) continue;
        const auto& p0 = mesh.positions[mesh.triangles[t][0]];
        const auto& p1 = mesh.positions[mesh.triangles[t][1]];
        const auto& p2 = mesh.positions[mesh.triangles[t][2]];
        const glm::dvec3 a = formats::toVec3(p0.data());
        const glm::dvec3 nrm = glm::cross(formats::toVec3(p1.data()) - a, formats::toVec3(p2.data()) - a);
        const double l = glm::length(nrm);
        if (!(l > 0)) continue;
        const glm::dvec3 un = nrm / l;
        const std::array<double, 4> q{un.x, un.y, un.z, -glm::dot(un, a)};
        bool known = false;
        for (const auto& e : planes)
            if (std::abs(e[0] - q[0]) < 1e-6 && std::abs(e[1] - q[1]) < 1e-6 && std::abs(e[2] - q[2]) < 1e-6 &&
                std::abs(e[3] - q[3]) < 1e-6 * scale)
                known = true;
        if (!known) planes.push_back(q);
    }
    return planes;
}

// Per pixel, the depth where the ray through its centre crosses a clip plane into clipped-away
// space. The whole far side of a clip plane is clipped away, so that is exact even where the ray
// crosses the plane outside the proxy (through a gap), which a cap raster would miss.
static void capExits(const CameraFrame& f, const Mesh& mesh, DepthBuffer* out) {
    out->cap_exit.clear();
    const auto planes = capPlanes(mesh);
    if (planes.empty()) return;
    const size_t n = size_t(f.width) * f.height;
    out->cap_exit.assign(n, std::numeric_limits<float>::infinity());
    for (uint32_t j = 0; j < f.height; ++j)
        for (uint32_t i = 0; i < f.width; ++i) {
            glm::dvec3 o, d;
            f.pixelRay(i, j, &o, &d);
            // With dir . N = 1 the ray parameter is the image-aligned depth.
            double best = std::numeric_limits<double>::infinity();
            for (const auto& p : planes) {
                const double f0 = p[0] * o[0] + p[1] * o[1] + p[2] * o[2] + p[3];
                const double f1 = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
                // An eye on the clipped-away side enters the kept side through the cap, where the
                // proxy's front surface already starts the integral: only crossings outward count.
                if (f0 <= 0 && f1 > 0) best = std::min(best, -f0 / f1);
            }
            out->cap_exit[size_t(j) * f.width + i] = float(best);
        }
}

void rasteriseDepth(const formats::Camera& camera, const Mesh& mesh, DepthBuffer* out) {
    const CameraFrame f = formats::cameraFrame(camera);
    out->width = camera.width;
    out->height = camera.height;
    const size_t n = size_t(camera.width) * camera.height;
    out->depth.assign(n, std::numeric_limits<float>::infinity());
    out->triangle.assign(n, UINT32_MAX);
    capExits(f, mesh, out);
    const bool perspective = !camera.isOrtho();
    // Near plane for perspective: a tiny fraction of the farthest vertex depth (never 0, where
    // projection divides by zero).
    double zmax = 0;
    for (const auto& p : mesh.positions) zmax = std::max(zmax, f.depth(formats::toVec3(p.data())));
    const double near = std::max(zmax * 1e-6, 1e-12);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        std::array<double, 3> p[3] = {mesh.positions[tri[0]], mesh.positions[tri[1]], mesh.positions[tri[2]]};
        double z[3] = {f.depth(formats::toVec3(p[0].data())), f.depth(formats::toVec3(p[1].data())),
                       f.depth(formats::toVec3(p[2].data()))};
        auto toScreen = [&](const std::array<double, 3>& q) {
            ScreenVertex s{};
            f.project(formats::toVec3(q.data()), &s.x, &s.y, &s.z);
            return s;
        };
        auto raster = [&](const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& c) {
            rasterTriangle(a, b, c, perspective, uint32_t(t), out, false);
        };
        if (!perspective || (z[0] >= near && z[1] >= near && z[2] >= near)) {
            raster(toScreen(p[0]), toScreen(p[1]), toScreen(p[2]));
            continue;
        }
        if (z[0] < near && z[1] < near && z[2] < near) continue;
        // Sutherland-Hodgman against z = near in world space, then a fan.
        std::array<double, 3> poly[4];
        int count = 0;
        for (int k = 0; k < 3; ++k) {
            const int k1 = (k + 1) % 3;
            const bool in0 = z[k] >= near, in1 = z[k1] >= near;
            if (in0) poly[count++] = p[k];
            if (in0 != in1) {
                const double s = (near - z[k]) / (z[k1] - z[k]);
                poly[count++] = {p[k][0] + s * (p[k1][0] - p[k][0]), p[k][1] + s * (p[k1][1] - p[k][1]),
                                 p[k][2] + s * (p[k1][2] - p[k][2])};
            }
        }
        for (int k = 1; k + 1 < count; ++k) raster(toScreen(poly[0]), toScreen(poly[k]), toScreen(poly[k + 1]));
    }
}

}  // namespace ibvr::baker
