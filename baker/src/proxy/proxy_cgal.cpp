// baker/src/proxy/proxy_cgal.cpp: every use of CGAL in the baker, kept in one translation unit because
// CGAL headers take about a minute to compile: alpha wrapping, edge-collapse simplification, plane
// clipping with caps, remeshing of flat faces, and the containment / manifold checks. All of it
// single-threaded and free of random seeds, so the same input gives the same mesh bytes (the bake
// is deterministic).
#include "proxy_internal.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/clip.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_distance_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_filter.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/LindstromTurk_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <CGAL/alpha_wrap_3.h>

#include <algorithm>
#include <cmath>
#include <exception>

namespace ibvr::baker {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;

SurfaceMesh toSurfaceMesh(const Mesh& mesh) {
    SurfaceMesh sm;
    sm.reserve(SurfaceMesh::size_type(mesh.positions.size()), SurfaceMesh::size_type(mesh.triangles.size() * 3 / 2),
               SurfaceMesh::size_type(mesh.triangles.size()));
    for (const auto& p : mesh.positions) sm.add_vertex(Point(p[0], p[1], p[2]));
    for (const auto& t : mesh.triangles)
        sm.add_face(SurfaceMesh::Vertex_index(t[0]), SurfaceMesh::Vertex_index(t[1]), SurfaceMesh::Vertex_index(t[2]));
    return sm;
}

// Copies vertices in index order (after garbage collection), so the output is reproducible.
Mesh fromSurfaceMesh(SurfaceMesh& sm) {
    sm.collect_garbage();
    Mesh out;
    out.positions.reserve(sm.number_of_vertices());
    for (auto v : sm.vertices()) {
        const Point& p = sm.point(v);
        out.positions.push_back({p.x(), p.y(), p.z()});
    }
    out.triangles.reserve(sm.number_of_faces());
    for (auto f : sm.faces()) {
        std::array<uint32_t, 3> tri{};
        int k = 0;
        for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
            if (k < 3) tri[size_t(k)] = uint32_t(v.idx());
            ++k;
        }
        if (k == 3) out.triangles.push_back(tri);
    }
    return out;
}

}  // namespace

Status alphaWrap(const Mesh& soup, double alpha, double offset, Mesh* out) {
    if (soup.triangles.empty()) return Status::error("wrap: nothing to wrap (the isosurface is empty)");
    std::vector<Point> points;
    points.reserve(soup.positions.size());
    for (const auto& p : soup.positions) points.emplace_back(p[0], p[1], p[2]);
    std::vector<std::array<size_t, 3>> faces;
    faces.reserve(soup.triangles.size());
    for (const auto& t : soup.triangles) faces.push_back({t[0], t[1], t[2]});
    SurfaceMesh wrap;
    try {
        CGAL::alpha_wrap_3(points, faces, alpha, offset, wrap);
    } catch (const std::exception& e) {
        return Status::error(std::string("wrap: CGAL alpha_wrap_3 failed: ") + e.what());
    }
    if (wrap.number_of_faces() == 0) return Status::error("wrap: CGAL alpha_wrap_3 returned an empty mesh");
    // The wrap is outward-oriented by construction; make sure anyway (cheap, and a flipped proxy
    // would silently invert every depth test downstream).
    if (!PMP::is_outward_oriented(wrap)) PMP::reverse_face_orientations(wrap);
    *out = fromSurfaceMesh(wrap);
    return Status::success();
}

Status simplifyMesh(Mesh* mesh, uint32_t target_faces, double max_distance) {
    if (mesh->triangles.size() <= target_faces) return Status::success();
    SurfaceMesh sm = toSurfaceMesh(*mesh);
    if (!CGAL::is_closed(sm)) return Status::error("simplify: input mesh is not closed");
    // A closed triangle mesh has E = 3F/2 edges; stop once below the target's edge count.
    SMS::Count_stop_predicate<SurfaceMesh> stop(size_t(target_faces) * 3 / 2);
    using BasePlacement = SMS::LindstromTurk_placement<SurfaceMesh>;
    // Bounded distance keeps each new vertex near the wrap, so the proxy does not sink toward the
    // visible matter; bounded normal change rejects collapses that fold triangles over (the source
    // of self-intersections, which the clipper must not see).
    SMS::Bounded_normal_change_filter<> filter;
    SMS::Bounded_distance_placement<BasePlacement, K> placement(max_distance);
    try {
        SMS::edge_collapse(
            sm, stop,
            CGAL::parameters::get_cost(SMS::LindstromTurk_cost<SurfaceMesh>()).get_placement(placement).filter(filter));
    } catch (const std::exception& e) {
        return Status::error(std::string("simplify: CGAL edge_collapse failed: ") + e.what());
    }
    *mesh = fromSurfaceMesh(sm);
    return Status::success();
}

bool meshSelfIntersects(const Mesh& mesh) {
    SurfaceMesh sm = toSurfaceMesh(mesh);
    return PMP::does_self_intersect(sm);
}

Status clipMeshCgal(Mesh* mesh, const std::array<double, 4>& plane) {
    SurfaceMesh sm = toSurfaceMesh(*mesh);
    // CGAL keeps the negative side of the plane; the contract keeps A x + B y + C z + D >= 0.
    K::Plane_3 cgal_plane(-plane[0], -plane[1], -plane[2], -plane[3]);
    try {
        PMP::clip(sm, cgal_plane, CGAL::parameters::clip_volume(true).throw_on_self_intersection(true));
    } catch (const PMP::Corefinement::Self_intersection_exception&) {
        return Status::error("clip: the proxy self-intersects; CGAL cannot clip it");
    } catch (const std::exception& e) {
        return Status::error(std::string("clip: CGAL clip failed: ") + e.what());
    }
    *mesh = fromSurfaceMesh(sm);
    return Status::success();
}

Status remeshFlatFacesCgal(Mesh* mesh, double edge_length) {
    SurfaceMesh sm = toSurfaceMesh(*mesh);
    try {
        // Edges where faces meet at more than 10 degrees (the rims of the flat faces) are kept in
        // place, split where longer than edge_length; the faces whose normal lies along an axis
        // are remeshed to edge_length, in their plane. The other faces are left as they are.
        auto constrained = sm.add_property_map<SurfaceMesh::Edge_index, bool>("e:constrained", false).first;
        PMP::detect_sharp_edges(sm, 10.0, constrained);
        std::vector<SurfaceMesh::Face_index> flat;
        for (auto f : faces(sm)) {
            const K::Vector_3 n = PMP::compute_face_normal(f, sm);
            if (std::max({std::abs(n.x()), std::abs(n.y()), std::abs(n.z())}) > 1.0 - 1e-9) flat.push_back(f);
        }
        PMP::isotropic_remeshing(
            flat, edge_length, sm,
            CGAL::parameters::number_of_iterations(3).edge_is_constrained_map(constrained).protect_constraints(false));
    } catch (const std::exception& e) {
        return Status::error(std::string("proxy: CGAL remeshing failed: ") + e.what());
    }
    sm.collect_garbage();
    *mesh = fromSurfaceMesh(sm);
    return Status::success();
}

bool meshIsClosedManifoldCgal(const Mesh& mesh, bool* self_intersects) {
    SurfaceMesh sm;
    for (const auto& p : mesh.positions) sm.add_vertex(Point(p[0], p[1], p[2]));
    for (const auto& t : mesh.triangles) {
        auto f = sm.add_face(SurfaceMesh::Vertex_index(t[0]), SurfaceMesh::Vertex_index(t[1]),
                             SurfaceMesh::Vertex_index(t[2]));
        if (f == SurfaceMesh::null_face()) return false;  // non-manifold or inconsistent orientation
    }
    bool ok = CGAL::is_closed(sm) && CGAL::is_valid_polygon_mesh(sm);
    for (auto v : sm.vertices())
        if (sm.is_isolated(v)) ok = false;
    if (self_intersects) *self_intersects = PMP::does_self_intersect(sm);
    return ok;
}

uint64_t countPointsOutside(const Mesh& mesh, const std::vector<std::array<double, 3>>& points,
                            double* max_distance_outside) {
    return countPointsOutside(
        mesh, points.size(), [&](size_t i) { return points[i]; }, max_distance_outside);
}

uint64_t countPointsOutside(const Mesh& mesh, size_t count, const std::function<std::array<double, 3>(size_t)>& point,
                            double* max_distance_outside) {
    using Primitive = CGAL::AABB_face_graph_triangle_primitive<SurfaceMesh>;
    using Traits = CGAL::AABB_traits<K, Primitive>;
    using Tree = CGAL::AABB_tree<Traits>;
    SurfaceMesh sm = toSurfaceMesh(mesh);
    Tree tree(faces(sm).first, faces(sm).second, sm);
    tree.accelerate_distance_queries();
    CGAL::Side_of_triangle_mesh<SurfaceMesh, K, CGAL::Default, Tree> inside(tree);
    uint64_t outside = 0;
    double max_sq = 0;
    for (size_t i = 0; i < count; ++i) {
        const std::array<double, 3> p = point(i);
        Point q(p[0], p[1], p[2]);
        if (inside(q) == CGAL::ON_UNBOUNDED_SIDE) {
            ++outside;
            max_sq = std::max(max_sq, CGAL::to_double(tree.squared_distance(q)));
        }
    }
    if (max_distance_outside) *max_distance_outside = std::sqrt(max_sq);
    return outside;
}

}  // namespace ibvr::baker
