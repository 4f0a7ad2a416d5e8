// baker/src/mesh/mesh.cpp: mesh bookkeeping and the closed/manifold/orientation checks of mesh.h.
#include <ibvr/baker/mesh.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

namespace ibvr::baker {

MeshBounds meshBounds(const Mesh& mesh) {
    MeshBounds b;
    for (const auto& p : mesh.positions) {
        if (b.empty) {
            b.min = p;
            b.max = p;
            b.empty = false;
            continue;
        }
        for (int a = 0; a < 3; ++a) {
            b.min[a] = std::min(b.min[a], p[a]);
            b.max[a] = std::max(b.max[a], p[a]);
        }
    }
    return b;
}

double signedVolume(const Mesh& mesh) {
    // Divergence theorem, relative to the first vertex to limit cancellation far from the origin.
    if (mesh.positions.empty()) return 0;
    const auto& o = mesh.positions[0];
    double v = 0;
    for (const auto& t : mesh.triangles) {
        const auto& a = mesh.positions[t[0]];
        const auto& b = mesh.positions[t[1]];
        const auto& c = mesh.positions[t[2]];
        double ax = a[0] - o[0], ay = a[1] - o[1], az = a[2] - o[2];
        double bx = b[0] - o[0], by = b[1] - o[1], bz = b[2] - o[2];
        double cx = c[0] - o[0], cy = c[1] - o[1], cz = c[2] - o[2];
        v += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx);
    }
    return v / 6.0;
}

Status checkClosedManifold(const Mesh& mesh, const std::string& name) {
    const size_t nv = mesh.positions.size();
    if (mesh.triangles.empty()) return Status::error(name + ": faces: the mesh has no triangles");
    for (size_t v = 0; v < nv; ++v)
        for (double c : mesh.positions[v])
            if (!std::isfinite(c))
                return Status::error(name + ": vertex " + std::to_string(v) + ": coordinate is not finite");
    // Directed edge -> count. A closed, consistently oriented edge-manifold mesh has every directed
    // edge exactly once and its reverse exactly once.
    std::unordered_map<uint64_t, uint32_t> directed;
    directed.reserve(mesh.triangles.size() * 3);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        for (int k = 0; k < 3; ++k)
            if (tri[k] >= nv)
                return Status::error(name + ": face " + std::to_string(t) + ": vertex index " + std::to_string(tri[k]) +
                                     " out of range (" + std::to_string(nv) + " vertices)");
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
            return Status::error(name + ": face " + std::to_string(t) + ": degenerate (repeated vertex)");
        for (int k = 0; k < 3; ++k) {
            uint64_t key = (uint64_t(tri[k]) << 32) | tri[(k + 1) % 3];
            if (++directed[key] > 1)
                return Status::error(name + ": edge " + std::to_string(tri[k]) + "-" +
                                     std::to_string(tri[(k + 1) % 3]) +
                                     ": used twice in the same direction (non-manifold or inconsistently oriented)");
        }
    }
    for (const auto& [key, count] : directed) {
        (void)count;
        uint64_t rev = (key << 32) | (key >> 32);
        if (!directed.count(rev))
            return Status::error(name + ": edge " + std::to_string(key >> 32) + "-" +
                                 std::to_string(key & 0xffffffffu) + ": border edge (the mesh is not closed)");
    }
    // Vertex-manifold: walking around a vertex through its outgoing edges must visit all its
    // triangles in one cycle. For vertex v, each triangle (v, a, b) maps a -> b; one cycle covers all.
    std::vector<uint32_t> degree(nv, 0);
    for (const auto& tri : mesh.triangles)
        for (int k = 0; k < 3; ++k) ++degree[tri[k]];
    std::unordered_map<uint64_t, uint32_t> next;  // (v, a) -> b
    next.reserve(mesh.triangles.size() * 3);
    for (const auto& tri : mesh.triangles)
        for (int k = 0; k < 3; ++k) next[(uint64_t(tri[k]) << 32) | tri[(k + 1) % 3]] = tri[(k + 2) % 3];
    std::vector<uint8_t> seen(nv, 0);
    for (const auto& tri : mesh.triangles) {
        for (int k = 0; k < 3; ++k) {
            uint32_t v = tri[k];
            if (seen[v]) continue;
            seen[v] = 1;
            uint32_t start = tri[(k + 1) % 3], a = start, steps = 0;
            do {
                auto it = next.find((uint64_t(v) << 32) | a);
                if (it == next.end()) break;
                a = it->second;
                ++steps;
            } while (a != start && steps <= degree[v]);
            if (steps != degree[v])
                return Status::error(name + ": vertex " + std::to_string(v) +
                                     ": not manifold (its triangles form more than one fan)");
        }
    }
    double vol = signedVolume(mesh);
    if (!(vol > 0))
        return Status::error(name + ": orientation: the mesh encloses a non-positive volume (" + std::to_string(vol) +
                             "); faces must be counter-clockwise seen from outside");
    return Status::success();
}

void flipOrientation(Mesh* mesh) {
    for (auto& t : mesh->triangles) std::swap(t[1], t[2]);
}

void compactVertices(Mesh* mesh) {
    std::vector<uint32_t> remap(mesh->positions.size(), UINT32_MAX);
    std::vector<std::array<double, 3>> kept;
    kept.reserve(mesh->positions.size());
    for (auto& t : mesh->triangles)
        for (auto& i : t) {
            if (remap[i] == UINT32_MAX) {
                remap[i] = uint32_t(kept.size());
                kept.push_back(mesh->positions[i]);
            }
            i = remap[i];
        }
    mesh->positions = std::move(kept);
}

formats::ProxyMesh toProxyMesh(const Mesh& mesh) {
    formats::ProxyMesh out;
    out.positions.reserve(mesh.positions.size() * 3);
    for (const auto& p : mesh.positions)
        for (double c : p) out.positions.push_back(float(c));
    out.indices.reserve(mesh.triangles.size() * 3);
    for (const auto& t : mesh.triangles)
        for (uint32_t i : t) out.indices.push_back(i);
    return out;
}

bool pointInsideClosedMesh(const Mesh& mesh, const std::array<double, 3>& p) {
    // Direction with irrational-looking components so grazing an edge or vertex is improbable.
    const double d[3] = {0.5773502691896258, 0.5883484054145521, 0.5662741554640110};
    int crossings = 0;
    for (const auto& t : mesh.triangles) {
        const auto& a = mesh.positions[t[0]];
        const auto& b = mesh.positions[t[1]];
        const auto& c = mesh.positions[t[2]];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double h[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]};
        double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
        if (det == 0) continue;
        double inv = 1.0 / det;
        double s[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
        double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) * inv;
        if (u < 0 || u > 1) continue;
        double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2], s[0] * e1[1] - s[1] * e1[0]};
        double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
        if (v < 0 || u + v > 1) continue;
        double tt = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
        if (tt > 0) ++crossings;
    }
    return (crossings & 1) != 0;
}

}  // namespace ibvr::baker
