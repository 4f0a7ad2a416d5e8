// baker/src/proxy/marching.cpp: isosurface extraction for the proxy (hand-written).
//
// No Debian package extracts an isosurface from a raw scalar grid in a form that fits here (VTK is
// not a dependency; CGAL meshes implicit functions by Delaunay refinement, far slower for a grid).
// This is marching cubes in its table-free, ambiguity-free form: each grid cell is split into the
// six Kuhn tetrahedra (all sharing the cell's main diagonal, so neighbouring cells agree on every
// shared face) and each tetrahedron is contoured by its 1/2/3-inside case. The surface is therefore
// consistent across cells without the 256-case table and its ambiguous cases; it has about twice as
// many triangles as table marching cubes, which does not matter because the alpha wrap re-meshes it.
// Vertices are shared along edges (keyed by the edge's lower grid point and its direction), so the
// soup is compact.
#include <ibvr/baker/proxy.h>

#include <cfloat>
#include <cmath>
#include <cstring>

namespace ibvr::baker {

namespace {

// Below any iso: the padding layer around the grid, so every surface closes just outside the box.
constexpr float kPad = -FLT_MAX;

// The six Kuhn tetrahedra: corners of the unit cell as bitmasks x|y<<1|z<<2, each a monotone path
// from corner 0 to corner 7 (one per axis order).
constexpr uint8_t kTets[6][4] = {
    {0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7},
};

struct Builder {
    int64_t px = 0, py = 0;  // padded layer size
    double iso = 0;
    std::array<double, 3> origin{}, spacing{};
    Mesh* mesh = nullptr;
    // Per layer of the padded grid: vertex id for an edge starting at (x, y) with direction mask m
    // (1..7), UINT32_MAX when not yet created. [0] = layer z, [1] = layer z + 1.
    std::vector<uint32_t> edge_ids[2];
    const float* layer[2] = {nullptr, nullptr};
    int64_t z = 0;  // padded z of layer 0

    float value(int corner, int64_t x, int64_t y) const {
        int64_t cx = x + (corner & 1), cy = y + ((corner >> 1) & 1);
        return layer[(corner >> 2) & 1][cy * px + cx];
    }
    std::array<double, 3> position(int corner, int64_t x, int64_t y) const {
        // Padded index P maps to voxel P - 1.
        return {origin[0] + double(x + (corner & 1) - 1) * spacing[0],
                origin[1] + double(y + ((corner >> 1) & 1) - 1) * spacing[1],
                origin[2] + double(z + ((corner >> 2) & 1) - 1) * spacing[2]};
    }
    uint32_t vertex(int c0, int c1, int64_t x, int64_t y) {
        if (c0 > c1) std::swap(c0, c1);  // Kuhn edges always go from a subset corner to a superset
        const int mask = c1 & ~c0;
        const int64_t sx = x + (c0 & 1), sy = y + ((c0 >> 1) & 1);
        const int l = (c0 >> 2) & 1;
        uint32_t& id = edge_ids[l][size_t((sy * px + sx) * 8 + mask)];
        if (id != UINT32_MAX) return id;
        const double v0 = value(c0, x, y), v1 = value(c1, x, y);
        double t = (iso - v0) / (v1 - v0);
        // An edge to the padding layer: put the crossing a quarter cell outside the boundary voxel.
        // (Interpolating toward the pad value would land on the voxel itself for every such edge
        // at once, collapsing triangles and opening the surface.)
        if (v1 == kPad) t = 0.25;
        if (v0 == kPad) t = 0.75;
        if (!(t >= 0)) t = 0;  // NaN-safe clamp
        if (t > 1) t = 1;
        const auto p0 = position(c0, x, y), p1 = position(c1, x, y);
        id = uint32_t(mesh->positions.size());
        mesh->positions.push_back(
            {p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1]), p0[2] + t * (p1[2] - p0[2])});
        return id;
    }
    void emit(uint32_t a, uint32_t b, uint32_t c, const std::array<double, 3>& outward) {
        const auto& pa = mesh->positions[a];
        const auto& pb = mesh->positions[b];
        const auto& pc = mesh->positions[c];
        double e1[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
        double e2[3] = {pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double d = n[0] * outward[0] + n[1] * outward[1] + n[2] * outward[2];
        if (n[0] == 0 && n[1] == 0 && n[2] == 0) return;  // zero area (iso exactly at a voxel value)
        if (d < 0) std::swap(b, c);
        mesh->triangles.push_back({a, b, c});
    }
    void cell(int64_t x, int64_t y) {
        float v[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
            v[c] = value(c, x, y);
            bool in = v[c] >= iso;
            any_in |= in;
            any_out |= !in;
        }
        if (!any_in || !any_out) return;
        for (const auto& tet : kTets) {
            int in[4], out[4], ni = 0, no = 0;
            for (int k = 0; k < 4; ++k) {
                if (v[tet[k]] >= iso)
                    in[ni++] = tet[k];
                else
                    out[no++] = tet[k];
            }
            if (ni == 0 || no == 0) continue;
            // Outward = from the inside corners' mean to the outside corners' mean (toward lower values).
            std::array<double, 3> outward{0, 0, 0};
            for (int k = 0; k < ni; ++k) {
                auto p = position(in[k], x, y);
                for (int a = 0; a < 3; ++a) outward[a] -= p[a] / ni;
            }
            for (int k = 0; k < no; ++k) {
                auto p = position(out[k], x, y);
                for (int a = 0; a < 3; ++a) outward[a] += p[a] / no;
            }
            if (ni == 1) {
                emit(vertex(in[0], out[0], x, y), vertex(in[0], out[1], x, y), vertex(in[0], out[2], x, y), outward);
            } else if (no == 1) {
                emit(vertex(out[0], in[0], x, y), vertex(out[0], in[1], x, y), vertex(out[0], in[2], x, y), outward);
            } else {
                // Quad (i0,o0) (i0,o1) (i1,o1) (i1,o0), split along one diagonal.
                uint32_t a = vertex(in[0], out[0], x, y), b = vertex(in[0], out[1], x, y);
                uint32_t c = vertex(in[1], out[1], x, y), d = vertex(in[1], out[0], x, y);
                emit(a, b, c, outward);
                emit(a, c, d, outward);
            }
        }
    }
};

}  // namespace

Status marchingCubes(const Volume& volume, double iso, Mesh* out) {
    const VolumeInfo& info = volume.info();
    *out = Mesh{};
    if (!std::isfinite(iso)) return Status::error(info.source + ": iso: not a finite value");
    const int64_t nx = info.dims[0], ny = info.dims[1], nz = info.dims[2];
    if (nx < 1 || ny < 1 || nz < 1) return Status::error(info.source + ": dims: empty volume");
    Builder b;
    b.px = nx + 2;
    b.py = ny + 2;
    b.iso = iso;
    b.origin = info.origin;
    b.spacing = info.spacing;
    b.mesh = out;
    const size_t layer_size = size_t(b.px * b.py);
    const float pad = kPad;
    std::vector<float> layers[2] = {std::vector<float>(layer_size, pad), std::vector<float>(layer_size, pad)};
    std::vector<float> plane(size_t(nx * ny));
    auto loadLayer = [&](int64_t padded_z, std::vector<float>& dst) -> Status {
        std::fill(dst.begin(), dst.end(), pad);
        if (padded_z < 1 || padded_z > nz) return Status::success();
        if (Status s = volume.readBox(0, 0, padded_z - 1, nx, ny, 1, plane.data()); !s.ok()) return s;
        for (int64_t y = 0; y < ny; ++y)
            std::memcpy(&dst[size_t((y + 1) * b.px + 1)], &plane[size_t(y * nx)], size_t(nx) * sizeof(float));
        return Status::success();
    };
    b.edge_ids[0].assign(layer_size * 8, UINT32_MAX);
    b.edge_ids[1].assign(layer_size * 8, UINT32_MAX);
    if (Status s = loadLayer(0, layers[0]); !s.ok()) return s;
    for (int64_t z = 0; z + 1 < nz + 2; ++z) {
        if (Status s = loadLayer(z + 1, layers[1]); !s.ok()) return s;
        b.z = z;
        b.layer[0] = layers[0].data();
        b.layer[1] = layers[1].data();
        for (int64_t y = 0; y + 1 < b.py; ++y)
            for (int64_t x = 0; x + 1 < b.px; ++x) b.cell(x, y);
        std::swap(layers[0], layers[1]);
        std::swap(b.edge_ids[0], b.edge_ids[1]);
        std::fill(b.edge_ids[1].begin(), b.edge_ids[1].end(), UINT32_MAX);
        if (out->triangles.size() > (1u << 28))
            return Status::error(info.source + ": iso: surface too large (over 2^28 triangles)");
    }
    return Status::success();
}

}  // namespace ibvr::baker
