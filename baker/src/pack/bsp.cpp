// baker/src/pack/bsp.cpp: BSP construction and back-to-front traversal (bsp.h).
#include <ibvr/baker/bsp.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace ibvr::baker {

namespace {

struct Plane {
    double a, b, c, d;
    double eval(const std::array<double, 3>& p) const { return a * p[0] + b * p[1] + c * p[2] + d; }
};

struct Builder {
    const BspParams& params;
    double eps;
    std::vector<std::array<double, 3>> positions;
    std::vector<std::array<uint32_t, 3>> tris;  // working triangles (grows with splits)
    std::vector<uint8_t> flags;
    std::vector<uint32_t> source;
    BspTree* out;

    // The plane of triangle t, rounded to float as it will be stored; false when degenerate.
    bool planeOf(uint32_t t, Plane* p) const {
        const auto& A = positions[tris[t][0]];
        const auto& B = positions[tris[t][1]];
        const auto& C = positions[tris[t][2]];
        double e1[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]}, e2[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (!(l > 0)) return false;
        float fa = float(n[0] / l), fb = float(n[1] / l), fc = float(n[2] / l);
        // d from the centroid, so the rounded plane passes through the triangle's middle.
        double cx = (A[0] + B[0] + C[0]) / 3, cy = (A[1] + B[1] + C[1]) / 3, cz = (A[2] + B[2] + C[2]) / 3;
        float fd = float(-(double(fa) * cx + double(fb) * cy + double(fc) * cz));
        *p = {fa, fb, fc, fd};
        return true;
    }

    // -1 back, +1 front, 0 coplanar, 2 straddling.
    int classify(uint32_t t, const Plane& p) const {
        bool front = false, back = false;
        for (uint32_t v : tris[t]) {
            double d = p.eval(positions[v]);
            if (d > eps)
                front = true;
            else if (d < -eps)
                back = true;
        }
        if (front && back) return 2;
        return front ? 1 : back ? -1 : 0;
    }

    // Splits t by p into front and back pieces (appended to tris); returns their indices.
    void split(uint32_t t, const Plane& p, std::map<std::pair<uint32_t, uint32_t>, uint32_t>& cut,
               std::vector<uint32_t>* front, std::vector<uint32_t>* back) {
        const std::array<uint32_t, 3> tri = tris[t];
        double d[3];
        for (int k = 0; k < 3; ++k) {
            d[k] = p.eval(positions[tri[size_t(k)]]);
            if (std::abs(d[k]) <= eps) d[k] = 0;
        }
        uint32_t fpoly[4], bpoly[4];
        int nf = 0, nb = 0;
        for (int k = 0; k < 3; ++k) {
            const int k1 = (k + 1) % 3;
            const uint32_t a = tri[size_t(k)], b = tri[size_t(k1)];
            if (d[k] >= 0) fpoly[nf++] = a;
            if (d[k] <= 0) bpoly[nb++] = a;
            if ((d[k] > 0 && d[k1] < 0) || (d[k] < 0 && d[k1] > 0)) {
                auto key = std::minmax(a, b);
                auto it = cut.find(key);
                uint32_t id;
                if (it != cut.end()) {
                    id = it->second;
                } else {
                    // Interpolate from the key's first vertex so both triangles of the edge get the
                    // bit-identical point.
                    const uint32_t lo = key.first, hi = key.second;
                    const double dl = p.eval(positions[lo]), dh = p.eval(positions[hi]);
                    const double s = dl / (dl - dh);
                    const auto& P = positions[lo];
                    const auto& Q = positions[hi];
                    id = uint32_t(positions.size());
                    positions.push_back({P[0] + s * (Q[0] - P[0]), P[1] + s * (Q[1] - P[1]), P[2] + s * (Q[2] - P[2])});
                    cut.emplace(key, id);
                }
                fpoly[nf++] = id;
                bpoly[nb++] = id;
            }
        }
        auto emit = [&](const uint32_t* poly, int n, std::vector<uint32_t>* dst) {
            for (int k = 1; k + 1 < n; ++k) {
                tris.push_back({poly[0], poly[k], poly[k + 1]});
                flags.push_back(flags[t]);
                source.push_back(source[t]);
                dst->push_back(uint32_t(tris.size() - 1));
            }
        };
        emit(fpoly, nf, front);
        emit(bpoly, nb, back);
    }
};

// The splitter among evenly spaced candidates, scored on an evenly spaced sample of `tris`: the
// fewest splits (weighted) and the best balance.
Plane chooseSplitter(const Builder& b, const std::vector<uint32_t>& tris, const BspParams& params) {
    const size_t n = tris.size();
    const size_t nc = std::min<size_t>(std::max<uint32_t>(params.candidates, 1), n);
    const size_t ns = std::min<size_t>(std::max<uint32_t>(params.sample, 1), n);
    Plane best{};
    double best_score = INFINITY;
    for (size_t c = 0; c < nc; ++c) {
        Plane p;
        if (!b.planeOf(tris[c * n / nc], &p)) continue;
        size_t f = 0, k = 0, s = 0;
        for (size_t i = 0; i < ns; ++i) {
            int cl = b.classify(tris[i * n / ns], p);
            if (cl == 1)
                ++f;
            else if (cl == -1)
                ++k;
            else if (cl == 2)
                ++s;
        }
        double score = double(s) * params.split_weight + std::abs(double(f) - double(k));
        if (score < best_score) {
            best_score = score;
            best = p;
        }
    }
    if (!(best_score < INFINITY)) {
        // Only degenerate planes among the candidates (cannot happen: zero-area triangles are
        // dropped above); keep the triangles here rather than loop.
        b.planeOf(tris[0], &best);
    }
    return best;
}

// The post-split mesh: vertices in first-use order, triangles in node order.
void emitMesh(const Builder& b, const std::vector<uint32_t>& order, BspTree* out) {
    std::vector<uint32_t> remap(b.positions.size(), UINT32_MAX);
    Mesh& m = out->mesh;
    for (uint32_t t : order) {
        std::array<uint32_t, 3> tri{};
        for (int k = 0; k < 3; ++k) {
            uint32_t v = b.tris[t][size_t(k)];
            if (remap[v] == UINT32_MAX) {
                remap[v] = uint32_t(m.positions.size());
                m.positions.push_back(b.positions[v]);
            }
            tri[size_t(k)] = remap[v];
        }
        m.triangles.push_back(tri);
        m.face_flags.push_back(b.flags[t]);
        out->source_triangle.push_back(b.source[t]);
    }
}

}  // namespace

Status buildBsp(const Mesh& mesh, const BspParams& params, BspTree* out) {
    *out = BspTree{};
    for (const auto& t : mesh.triangles)
        for (uint32_t i : t)
            if (i >= mesh.positions.size()) return Status::error("bsp: triangle vertex index out of range");
    const MeshBounds bounds = meshBounds(mesh);
    const double size = bounds.empty ? 1.0
                                     : std::max({bounds.max[0] - bounds.min[0], bounds.max[1] - bounds.min[1],
                                                 bounds.max[2] - bounds.min[2], 1e-30});
    Builder b{params, params.epsilon * size, mesh.positions, mesh.triangles, {}, {}, out};
    b.flags.resize(mesh.triangles.size());
    b.source.resize(mesh.triangles.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        b.flags[t] = mesh.faceFlags(t);
        b.source[t] = uint32_t(t);
    }
    struct Work {
        int32_t node;
        std::vector<uint32_t> tris;
    };
    std::vector<Work> stack;
    std::vector<uint32_t> all;
    for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
        Plane p;
        if (b.planeOf(t, &p)) all.push_back(t);  // zero-area triangles draw nothing; drop them
    }
    if (all.empty()) return Status::success();
    out->nodes.push_back({});
    stack.push_back({0, std::move(all)});
    std::vector<uint32_t> order;  // output triangles (working indices) in node order
    while (!stack.empty()) {
        Work w = std::move(stack.back());
        stack.pop_back();
        const Plane best = chooseSplitter(b, w.tris, params);
        std::vector<uint32_t> front, back;
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> cut;
        formats::BspNode& node = out->nodes[size_t(w.node)];
        node.plane[0] = float(best.a);
        node.plane[1] = float(best.b);
        node.plane[2] = float(best.c);
        node.plane[3] = float(best.d);
        node.first_triangle = uint32_t(order.size());
        for (uint32_t t : w.tris) {
            int cl = b.classify(t, best);
            if (cl == 0)
                order.push_back(t);
            else if (cl == 1)
                front.push_back(t);
            else if (cl == -1)
                back.push_back(t);
            else {
                b.split(t, best, cut, &front, &back);
                ++out->splits;
            }
        }
        // Split pieces can be slivers whose vertices all lie within eps of the plane: they are
        // coplanar, so they belong to this node (drawn with it) rather than to a child.
        auto settle = [&](std::vector<uint32_t>& side) {
            std::vector<uint32_t> keep;
            keep.reserve(side.size());
            for (uint32_t t : side) {
                Plane p;
                if (!b.planeOf(t, &p)) continue;  // zero-area piece
                if (b.classify(t, best) == 0)
                    order.push_back(t);
                else
                    keep.push_back(t);
            }
            side.swap(keep);
        };
        settle(front);
        settle(back);
        formats::BspNode& node2 = out->nodes[size_t(w.node)];
        node2.triangle_count = uint32_t(order.size()) - node2.first_triangle;
        if (out->nodes.size() + 2 > (1u << 27)) return Status::error("bsp: too many nodes");
        if (!back.empty()) {
            int32_t id = int32_t(out->nodes.size());
            out->nodes.push_back({});
            out->nodes[size_t(w.node)].back = id;
            stack.push_back({id, std::move(back)});
        }
        if (!front.empty()) {
            int32_t id = int32_t(out->nodes.size());
            out->nodes.push_back({});
            out->nodes[size_t(w.node)].front = id;
            stack.push_back({id, std::move(front)});
        }
    }
    emitMesh(b, order, out);
    return Status::success();
}

void bspBackToFront(const std::vector<formats::BspNode>& nodes, const std::array<double, 3>& eye,
                    std::vector<uint32_t>* order) {
    order->clear();
    if (nodes.empty()) return;
    // Explicit stack: entries are node indices to expand (>= 0) or node triangle lists to emit
    // (encoded as -(node + 1)).
    std::vector<int64_t> stack{0};
    while (!stack.empty()) {
        const int64_t e = stack.back();
        stack.pop_back();
        if (e < 0) {
            const formats::BspNode& n = nodes[size_t(-e - 1)];
            for (uint32_t t = 0; t < n.triangle_count; ++t) order->push_back(n.first_triangle + t);
            continue;
        }
        const formats::BspNode& n = nodes[size_t(e)];
        const double side = double(n.plane[0]) * eye[0] + double(n.plane[1]) * eye[1] + double(n.plane[2]) * eye[2] +
                            double(n.plane[3]);
        // Eye in front: back, node, front (pushed in reverse).
        const int32_t first = side > 0 ? n.back : n.front;
        const int32_t last = side > 0 ? n.front : n.back;
        if (last >= 0) stack.push_back(last);
        stack.push_back(-e - 1);
        if (first >= 0) stack.push_back(first);
    }
}

}  // namespace ibvr::baker
