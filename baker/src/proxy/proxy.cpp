// baker/src/proxy/proxy.cpp: the proxy builders of proxy.h (iso proxy, bounding sphere cut to a box, user mesh) and
// clipping with caps; the CGAL work itself lives in proxy_cgal.cpp.
#include "proxy_internal.h"

#include "../common/clock.h"

#include <ibvr/baker/mesh_io.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

namespace ibvr::baker {

using detail::seconds;

namespace {

double largestSpacing(const VolumeInfo& info) { return std::max({info.spacing[0], info.spacing[1], info.spacing[2]}); }

// Visible voxels: TF opacity above the threshold and value >= iso (for --iso auto the second
// condition is implied). Returns the voxels on the visible region's boundary (a 6-neighbour not
// visible, or on the grid's edge): a closed surface that contains them contains the whole region
// unless it pokes into the region's interior, which the wrap's offset rules out. With `coarse`
// active, also marks the blocks that hold visible voxels.
// A voxel by its grid indices (6 bytes: max_dim is 2^15), so that the boundary of a large volume's
// visible region costs a quarter of what world points would.
struct VoxelIndex {
    uint16_t x, y, z;
};

struct VisibleSet {
    Status status = Status::success();  // the first read error
    uint64_t count = 0;
    std::vector<VoxelIndex> boundary;
    CoarseOccupancy coarse;  // marked when active (flags sized)

    std::array<double, 3> world(const VolumeInfo& info, size_t i) const {
        const VoxelIndex& v = boundary[i];
        return {info.origin[0] + double(v.x) * info.spacing[0], info.origin[1] + double(v.y) * info.spacing[1],
                info.origin[2] + double(v.z) * info.spacing[2]};
    }
};

// The visibility rule per value: a table for integer data whose range is small (every value the
// file can hold is an integer there, so the table gives exactly what evaluating the TF gives), the
// transfer function itself otherwise.
class VisibleTest {
public:
    VisibleTest(const VolumeInfo& info, const TransferFunction& tf, double iso, double threshold)
        : m_tf(tf), m_iso(iso), m_threshold(threshold) {
        const bool integer = info.source_type != ScalarType::Float32 && info.source_type != ScalarType::Float64;
        const double range = info.value_max - info.value_min;
        if (!integer || !(range >= 0) || range > double(1 << 20) || std::floor(info.value_min) != info.value_min)
            return;
        m_lo = info.value_min;
        m_table.resize(size_t(range) + 1);
        for (size_t i = 0; i < m_table.size(); ++i) m_table[i] = evaluate(float(m_lo + double(i))) ? 1 : 0;
    }
    bool operator()(float v) const {
        const double i = double(v) - m_lo;
        if (i >= 0 && i < double(m_table.size()) && i == std::floor(i)) return m_table[size_t(i)] != 0;
        return evaluate(v);
    }

private:
    bool evaluate(float v) const {
        float rgba[4];
        m_tf.evaluate(v, rgba);
        return v >= m_iso && rgba[3] > m_threshold;
    }
    const TransferFunction& m_tf;
    double m_iso, m_threshold;
    double m_lo = 0;
    std::vector<uint8_t> m_table;
};

// One run of z planes [z0, z1) of classify(): its own window of three planes and its own lists,
// joined in z order afterwards, so the result does not depend on the thread count.
void classifyPlanes(const Volume& volume, const VisibleTest& visible, int64_t z0, int64_t z1, CoarseOccupancy* coarse,
                    VisibleSet* out) {
    const VolumeInfo& info = volume.info();
    const int64_t nx = info.dims[0], ny = info.dims[1], nz = info.dims[2];
    const size_t plane = size_t(nx * ny);
    std::vector<uint8_t> vis[3] = {std::vector<uint8_t>(plane, 0), std::vector<uint8_t>(plane, 0),
                                   std::vector<uint8_t>(plane, 0)};
    std::vector<float> values(plane);
    auto load = [&](int64_t z, std::vector<uint8_t>& dst) {
        if (z < 0 || z >= nz) {
            std::fill(dst.begin(), dst.end(), uint8_t(0));
            return true;
        }
        out->status = volume.readBox(0, 0, z, nx, ny, 1, values.data());
        for (size_t i = 0; i < plane; ++i) dst[i] = visible(values[i]) ? 1 : 0;
        return out->status.ok();
    };
    if (!load(z0 - 1, vis[0]) || !load(z0, vis[1])) return;
    for (int64_t z = z0; z < z1; ++z) {
        // vis[0] = z - 1, vis[1] = z, vis[2] = z + 1
        if (!load(z + 1, vis[2])) return;
        for (int64_t y = 0; y < ny; ++y)
            for (int64_t x = 0; x < nx; ++x) {
                const size_t i = size_t(y * nx + x);
                if (!vis[1][i]) continue;
                ++out->count;
                if (coarse) coarse->mark(x, y, z);
                const bool edge = x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1;
                if (edge || !vis[1][i - 1] || !vis[1][i + 1] || !vis[1][i - size_t(nx)] || !vis[1][i + size_t(nx)] ||
                    !vis[0][i] || !vis[2][i])
                    out->boundary.push_back({uint16_t(x), uint16_t(y), uint16_t(z)});
            }
        std::swap(vis[0], vis[1]);
        std::swap(vis[1], vis[2]);
    }
}

// Classifies every voxel with `threads` workers over runs of whole blocks of z planes (so no two
// workers mark the same block). `block`: the coarse blocks to mark, {0, 0, 0} for none.
Status classify(const Volume& volume, const TransferFunction& tf, double iso, double threshold,
                const std::array<int64_t, 3>& block, unsigned threads, VisibleSet* out) {
    const VolumeInfo& info = volume.info();
    const VisibleTest visible(info, tf, iso, threshold);
    if (block[0] > 0) out->coarse.reset(info, block);
    const int64_t nz = info.dims[2];
    const int64_t bz = block[0] > 0 ? block[2] : 1;
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    // About four runs per worker, each a whole number of blocks.
    const int64_t runs_wanted = std::max<int64_t>(1, std::min<int64_t>(int64_t(threads) * 4, nz));
    const int64_t run = std::max<int64_t>(1, (nz + runs_wanted - 1) / runs_wanted + bz - 1) / bz * bz;
    const int64_t runs = (nz + run - 1) / run;
    std::vector<VisibleSet> parts(static_cast<size_t>(runs));
    CoarseOccupancy* coarse = block[0] > 0 ? &out->coarse : nullptr;
    std::atomic<int64_t> next{0};
    auto work = [&] {
        for (int64_t r = next++; r < runs; r = next++)
            classifyPlanes(volume, visible, r * run, std::min(nz, (r + 1) * run), coarse, &parts[size_t(r)]);
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::min<unsigned>(threads, unsigned(runs)); ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    size_t total = 0;
    for (VisibleSet& part : parts) {
        if (!part.status.ok()) return part.status;
        total += part.boundary.size();
    }
    out->boundary.reserve(total);
    for (VisibleSet& part : parts) {
        out->count += part.count;
        out->boundary.insert(out->boundary.end(), part.boundary.begin(), part.boundary.end());
        std::vector<VoxelIndex>().swap(part.boundary);  // freed as it is joined
    }
    return Status::success();
}

Status resolveIso(const VolumeInfo& info, const TransferFunction& tf, const ProxyParams& params, double* iso) {
    *iso = params.iso;
    if (std::isnan(*iso)) {
        *iso = tf.lowestVisibleValue(params.opacity_threshold);
        if (std::isnan(*iso))
            return Status::error(tf.name + ": opacity: no value has opacity above " +
                                 std::to_string(params.opacity_threshold) + " (nothing is visible)");
    }
    if (!std::isfinite(*iso)) return Status::paramError("iso", "iso: not a finite value");
    (void)info;
    return Status::success();
}

void setAllFlags(Mesh* mesh, uint8_t flags) { mesh->face_flags.assign(mesh->triangles.size(), flags); }

// What both proxies begin with: a fresh report, the face target checked, the isovalue resolved and
// the visible voxels classified (`keep_all`: every one of them, for the sphere; `block`: the coarse
// blocks to mark, {0, 0, 0} for none).
Status startProxy(const Volume& volume, const TransferFunction& tf, const ProxyParams& params, bool keep_all,
                  const std::array<int64_t, 3>& block, ProxyReport* r, double* iso, VisibleSet* visible) {
    *r = ProxyReport{};
    if (params.faces < 4) return Status::paramError("faces", "faces: must be at least 4");
    if (Status s = resolveIso(volume.info(), tf, params, iso); !s.ok()) return s;
    r->iso = *iso;
    if (!keep_all && params.progress) params.progress("mc", 0, 2);
    if (Status s = classify(volume, tf, *iso, params.opacity_threshold, block, params.threads, visible); !s.ok())
        return s;
    r->visible_voxels = visible->count;
    return Status::success();
}

// The surface the wrap starts from: marching cubes of the volume itself at the isovalue when it
// fits the coarse budget, else of the conservative coarse occupancy grid (occupancy.cpp).
Status wrapInput(const Volume& volume, double iso, const VisibleSet& visible, Mesh* soup) {
    if (visible.coarse.flags.empty()) return marchingCubes(volume, iso, soup);
    return coarseOccupancySoup(visible.coarse, volume.info(), soup);
}

}  // namespace

Status buildIsoProxy(const Volume& volume, const TransferFunction& tf, const ProxyParams& params, Mesh* out,
                     ProxyReport* report) {
    ProxyReport local;
    ProxyReport& r = report ? *report : local;
    const double t0 = seconds();
    double iso = 0;
    VisibleSet visible;
    const VolumeInfo& info = volume.info();
    const std::array<int64_t, 3> block = coarseBlockSize(info, params.coarse_cells);
    const bool coarse = block[0] > 1 || block[1] > 1 || block[2] > 1;
    const std::array<int64_t, 3> no_block{0, 0, 0};
    if (Status s = startProxy(volume, tf, params, false, coarse ? block : no_block, &r, &iso, &visible); !s.ok())
        return s;
    r.coarse_block = coarse ? block : std::array<int64_t, 3>{1, 1, 1};
    if (visible.count == 0)
        return Status::error(info.source + ": no voxel is visible with this transfer function and iso " +
                             std::to_string(iso));
    Mesh soup;
    if (Status s = wrapInput(volume, iso, visible, &soup); !s.ok()) return s;
    r.mc_triangles = soup.triangles.size();
    if (params.progress) params.progress("mc", 2, 2);
    r.seconds_mc = seconds() - t0;

    const double voxel = largestSpacing(info);
    double alpha = params.alpha_voxels * voxel;
    bool alpha_adapted = false;
    if (coarse && params.adapt_alpha) {
        // A ball smaller than a coarse cell would only trace the cells' staircase.
        for (int a = 0; a < 3; ++a) alpha = std::max(alpha, double(r.coarse_block[size_t(a)]) * info.spacing[a]);
        // On the coarse grid the first wrap is sized ahead: a wrap has about kWrapTrianglesPerArea
        // triangles per alpha^2 of the surface it follows (1.3 to 1.5 measured on CT, angiography and
        // botany; equilateral triangles of edge alpha would give 2.3), and a wrap at a ball too small
        // for the face budget costs several times the one that fits it. The rule is the one below
        // (re-wrap at 1.15 sqrt(wrap / faces) alpha), applied to the predicted wrap; the measured
        // one may still correct it once.
        constexpr double kWrapTrianglesPerArea = 1.4;
        const double predicted = kWrapTrianglesPerArea * meshArea(soup) / (alpha * alpha);
        if (predicted > 4.0 * double(params.faces)) alpha *= 1.15 * std::sqrt(predicted / double(params.faces));
    }
    double offset = params.offset_voxels * voxel;
    Mesh mesh;
    for (int attempt = 1; attempt <= std::max(1, params.max_attempts); ++attempt) {
        r.attempts = attempt;
        double t1 = seconds();
        if (params.progress) params.progress("wrap", uint64_t(attempt - 1), uint64_t(params.max_attempts));
        if (Status s = alphaWrap(soup, alpha, offset, &mesh); !s.ok()) return s;
        r.wrap_triangles = mesh.triangles.size();
        // A wrap far finer than the face budget (a rib cage at 2 voxels) can only be simplified by
        // chords that cut through thin structures, and the containment check would then grow the
        // offset everywhere (ct_chest: 19.6 mm). A wrap's triangle count falls roughly with alpha^2,
        // so once, re-wrap with a ball a little larger than the one that gives the budget: gaps narrower than that
        // ball are filled instead (ct_chest: alpha 2 -> 5.2 voxels, final offset 2.95 mm instead of 19.6).
        if (!alpha_adapted && params.adapt_alpha && r.wrap_triangles > 4 * size_t(params.faces)) {
            alpha_adapted = true;
            alpha *= 1.15 * std::sqrt(double(r.wrap_triangles) / double(params.faces));
            if (Status s = alphaWrap(soup, alpha, offset, &mesh); !s.ok()) return s;
            r.wrap_triangles = mesh.triangles.size();
        }
        r.alpha = alpha;
        double t2 = seconds();
        r.seconds_wrap += t2 - t1;
        if (params.progress) params.progress("simplify", 0, 1);
        if (Status s = simplifyMesh(&mesh, params.faces, 0.5 * offset); !s.ok()) return s;
        double t3 = seconds();
        r.seconds_simplify += t3 - t2;
        if (params.progress) params.progress("check", 0, 1);
        double worst = 0;
        r.checked_voxels = visible.boundary.size();
        r.outside_voxels = countPointsOutside(
            mesh, visible.boundary.size(), [&](size_t i) { return visible.world(info, i); }, &worst);
        r.seconds_check += seconds() - t3;
        r.offset = offset;
        if (r.outside_voxels == 0) break;
        // Simplification moved the surface inward somewhere: grow the offset by the worst depth (plus
        // half a voxel of margin) and wrap again.
        offset += worst + 0.5 * voxel;
    }
    if (r.outside_voxels != 0)
        return Status::paramError("faces", info.source + ": proxy: " + std::to_string(r.outside_voxels) +
                                               " visible voxels remain outside the simplified proxy after " +
                                               std::to_string(r.attempts) + " attempts (raise faces)");
    setAllFlags(&mesh, kFaceOuter);
    if (!params.clip.empty())
        if (Status s = clipMesh(&mesh, params.clip); !s.ok()) return s;
    r.final_triangles = mesh.triangles.size();
    if (Status s = checkClosedManifold(mesh, "proxy"); !s.ok()) return s;
    *out = std::move(mesh);
    return Status::success();
}

namespace {

// Icosahedron subdivided `level` times, vertices on the unit sphere; deterministic vertex order.
Mesh icosphere(int level) {
    const double g = (1.0 + std::sqrt(5.0)) / 2.0;
    Mesh m;
    m.positions = {{-1, g, 0},  {1, g, 0},  {-1, -g, 0}, {1, -g, 0}, {0, -1, g},  {0, 1, g},
                   {0, -1, -g}, {0, 1, -g}, {g, 0, -1},  {g, 0, 1},  {-g, 0, -1}, {-g, 0, 1}};
    m.triangles = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                   {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                   {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    auto normalise = [](std::array<double, 3>& p) {
        double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        for (double& c : p) c /= l;
    };
    for (auto& p : m.positions) normalise(p);
    for (int l = 0; l < level; ++l) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
        auto midpoint = [&](uint32_t a, uint32_t b) {
            auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            std::array<double, 3> p{(m.positions[a][0] + m.positions[b][0]) / 2,
                                    (m.positions[a][1] + m.positions[b][1]) / 2,
                                    (m.positions[a][2] + m.positions[b][2]) / 2};
            normalise(p);
            uint32_t id = uint32_t(m.positions.size());
            m.positions.push_back(p);
            mid.emplace(key, id);
            return id;
        };
        std::vector<std::array<uint32_t, 3>> next;
        next.reserve(m.triangles.size() * 4);
        for (const auto& t : m.triangles) {
            uint32_t a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
            next.push_back({t[0], a, c});
            next.push_back({t[1], b, a});
            next.push_back({t[2], c, b});
            next.push_back({a, b, c});
        }
        m.triangles = std::move(next);
    }
    return m;
}

}  // namespace

Mesh makeIcosphere(const std::array<double, 3>& centre, double radius, uint32_t faces) {
    // Level whose face count 20 * 4^L is closest to `faces` in ratio.
    int level = 0;
    while (level < 7 && std::abs(std::log(20.0 * std::pow(4.0, level + 1) / faces)) <
                            std::abs(std::log(20.0 * std::pow(4.0, level) / faces)))
        ++level;
    Mesh m = icosphere(level);
    // The faces of an inscribed polyhedron cut inside the sphere; scale so the nearest face plane is
    // at `radius` (the polyhedron then contains the whole sphere).
    double min_plane = 1.0;
    for (const auto& t : m.triangles) {
        const auto& a = m.positions[t[0]];
        const auto& b = m.positions[t[1]];
        const auto& c = m.positions[t[2]];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        min_plane = std::min(min_plane, (n[0] * a[0] + n[1] * a[1] + n[2] * a[2]) / l);
    }
    const double scale = radius / min_plane;
    for (auto& p : m.positions)
        for (int k = 0; k < 3; ++k) p[size_t(k)] = centre[size_t(k)] + p[size_t(k)] * scale;
    return m;
}

Status buildSphereProxy(const Volume& volume, const TransferFunction& tf, const ProxyParams& params, Mesh* out,
                        ProxyReport* report) {
    ProxyReport local;
    ProxyReport& r = report ? *report : local;
    const VolumeInfo& info = volume.info();
    const double t0 = seconds();
    double iso = 0;
    VisibleSet visible;
    if (Status s = startProxy(volume, tf, params, true, {0, 0, 0}, &r, &iso, &visible); !s.ok()) return s;
    // The boundary voxels suffice: every visible voxel lies on a segment between two of them (walk
    // along x both ways until the region ends), and a ball holding both ends holds the segment.
    const size_t n = visible.boundary.size();
    if (n == 0) return Status::error(info.source + ": no voxel is visible with this transfer function");
    auto pt = [&](size_t i) { return visible.world(info, i); };
    // Ritter's bounding sphere (two sweeps, then grow), exact enough: the result bounds every point.
    auto dist2 = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
        return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]);
    };
    // The first sweep also finds the visible voxels' bounding box (the cut below).
    std::array<double, 3> a = pt(0), b = pt(0), lo = pt(0), hi = pt(0);
    for (size_t i = 0; i < n; ++i) {
        const auto p = pt(i);
        if (dist2(p, a) > dist2(b, a)) b = p;
        for (size_t k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    }
    a = b;
    for (size_t i = 0; i < n; ++i)
        if (const auto p = pt(i); dist2(p, b) > dist2(a, b)) a = p;
    std::array<double, 3> c{(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2};
    double rad = std::sqrt(dist2(a, b)) / 2;
    for (size_t i = 0; i < n; ++i) {
        const auto p = pt(i);
        double d = std::sqrt(dist2(p, c));
        if (d > rad) {
            double nr = (rad + d) / 2;
            double k = (nr - rad) / d;
            for (int a2 = 0; a2 < 3; ++a2) c[size_t(a2)] += (p[size_t(a2)] - c[size_t(a2)]) * k;
            rad = nr;
        }
    }
    // Trilinear reconstruction reaches up to one voxel diagonal beyond a visible voxel.
    const double diag = std::sqrt(info.spacing[0] * info.spacing[0] + info.spacing[1] * info.spacing[1] +
                                  info.spacing[2] * info.spacing[2]);
    rad += diag;
    Mesh mesh = makeIcosphere(c, rad, params.faces);
    r.offset = diag;
    // Cut to the box that can hold anything visible: the visible voxels' bounds one voxel wider
    // each way (the trilinear reach along an axis), within the volume's box (nothing is sampled
    // outside it). Where the visible matter reaches the volume's faces (the cut faces of a scan),
    // the proxy then lies on them: a ray that misses the box draws nothing, and the depth walk
    // starts where the ray enters the data, so it cannot settle in the empty space in front of a
    // cut face that a key view sees edge-on (docs/benchmarks.md, "The sphere cut to the box").
    const auto box_lo = info.boxMin(), box_hi = info.boxMax();
    double sphere_edge = 0;  // the icosphere's longest edge
    for (const auto& t : mesh.triangles)
        for (size_t e = 0; e < 3; ++e)
            sphere_edge = std::max(sphere_edge, std::sqrt(dist2(mesh.positions[t[e]], mesh.positions[t[(e + 1) % 3]])));
    bool cut = false;
    for (size_t a2 = 0; a2 < 3; ++a2) {
        lo[a2] = std::max(lo[a2] - info.spacing[a2], box_lo[a2]);
        hi[a2] = std::min(hi[a2] + info.spacing[a2], box_hi[a2]);
        if (!(hi[a2] - lo[a2] > 1e-6 * rad)) continue;  // a flat volume: the sphere stays whole along it
        std::array<double, 4> plane{0, 0, 0, 0};        // keeps A x + B y + C z + D >= 0
        plane[a2] = 1, plane[3] = -lo[a2];
        if (c[a2] - rad < lo[a2]) {
            if (Status s = clipMeshCgal(&mesh, plane); !s.ok()) return s;
            cut = true;
        }
        plane[a2] = -1, plane[3] = hi[a2];
        if (c[a2] + rad > hi[a2]) {
            if (Status s = clipMeshCgal(&mesh, plane); !s.ok()) return s;
            cut = true;
        }
    }
    // The cuts come out as a few large triangles, and a triangle blends every view its corners
    // select: large ones blend up to 12 views over much of the screen, 1.6 times the frame time
    // zoomed in (docs/benchmarks.md). Remeshed to the icosphere's edge length they cost less
    // than the whole sphere did.
    if (cut)
        if (Status s = remeshFlatFacesCgal(&mesh, sphere_edge); !s.ok()) return s;
    setAllFlags(&mesh, kFaceOuter);
    if (!params.clip.empty())
        if (Status s = clipMesh(&mesh, params.clip); !s.ok()) return s;
    r.final_triangles = mesh.triangles.size();
    r.seconds_wrap = seconds() - t0;
    if (Status s = checkClosedManifold(mesh, "proxy"); !s.ok()) return s;
    *out = std::move(mesh);
    return Status::success();
}

Status loadUserProxy(const std::string& path, const ProxyParams& params, Mesh* out) {
    Mesh mesh;
    if (Status s = readMesh(path, &mesh); !s.ok()) return s;
    compactVertices(&mesh);
    // A consistently but inwardly oriented mesh (common after exports with flipped normals) is
    // turned outward; everything else must already be a valid closed manifold.
    if (signedVolume(mesh) < 0) flipOrientation(&mesh);
    if (Status s = checkClosedManifold(mesh, path); !s.ok()) return s;
    mesh.face_flags.clear();  // nothing is known about what lies in front of a user's faces
    if (!params.clip.empty())
        if (Status s = clipMesh(&mesh, params.clip); !s.ok()) return Status::error(path + ": " + s.message);
    if (Status s = checkClosedManifold(mesh, path + " (after clipping)"); !s.ok()) return s;
    *out = std::move(mesh);
    return Status::success();
}

Status clipMesh(Mesh* mesh, const std::vector<std::array<double, 4>>& planes) {
    if (planes.empty()) return Status::success();
    bool all_outer = !mesh->triangles.empty();
    for (size_t t = 0; t < mesh->triangles.size(); ++t)
        if (!(mesh->faceFlags(t) & kFaceOuter)) all_outer = false;
    const MeshBounds bounds = meshBounds(*mesh);
    const double scale =
        std::max({bounds.max[0] - bounds.min[0], bounds.max[1] - bounds.min[1], bounds.max[2] - bounds.min[2], 1e-30});
    std::vector<std::array<double, 4>> unit;
    for (size_t i = 0; i < planes.size(); ++i) {
        const auto& p = planes[i];
        double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        if (!(l > 0) || !std::isfinite(l) || !std::isfinite(p[3]))
            return Status::paramError(
                "clip", "clip " + std::to_string(i + 1) + ": plane normal (A,B,C) must be finite and non-zero");
        unit.push_back({p[0] / l, p[1] / l, p[2] / l, p[3] / l});
        if (Status s = clipMeshCgal(mesh, unit.back()); !s.ok()) return s;
        if (mesh->triangles.empty())
            return Status::paramError("clip", "clip " + std::to_string(i + 1) + ": the plane removes the whole proxy");
    }
    // Cap faces lie in a clip plane and face its removed side (kFaceCap); every other face keeps the
    // input's kFaceOuter (CGAL does not carry face properties through the corefinement).
    const double eps = 1e-9 * scale;
    mesh->face_flags.assign(mesh->triangles.size(), all_outer ? kFaceOuter : uint8_t(0));
    for (size_t t = 0; t < mesh->triangles.size(); ++t) {
        const auto& tri = mesh->triangles[t];
        const auto& a = mesh->positions[tri[0]];
        const auto& b = mesh->positions[tri[1]];
        const auto& c = mesh->positions[tri[2]];
        for (const auto& p : unit) {
            auto d = [&](const std::array<double, 3>& q) { return p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3]; };
            if (std::abs(d(a)) <= eps && std::abs(d(b)) <= eps && std::abs(d(c)) <= eps) {
                mesh->face_flags[t] = kFaceCap;
                break;
            }
        }
    }
    return Status::success();
}

}  // namespace ibvr::baker
