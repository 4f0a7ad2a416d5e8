// fuzz/fuzz_mesh.cpp: libFuzzer target for the user-mesh readers (PLY ascii/binary, OBJ, OFF) and
// the closed/manifold check that follows them. Seed corpus: tests/corpus/mesh (replayed by
// tests/baker/test_mesh_io.cpp). Limits are tightened so that inputs cannot make the fuzzer spend its
// time on legitimate huge allocations; the caps themselves are what is under test.
//   ./fuzz_mesh -max_total_time=30 ../tests/corpus/mesh
#include <ibvr/baker/mesh_io.h>

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    ibvr::baker::MeshLimits limits;
    limits.max_vertices = 1u << 16;
    limits.max_faces = 1u << 16;
    limits.max_triangles = 1u << 17;
    for (auto format : {ibvr::baker::MeshFileFormat::Auto, ibvr::baker::MeshFileFormat::Ply,
                        ibvr::baker::MeshFileFormat::Obj, ibvr::baker::MeshFileFormat::Off}) {
        ibvr::baker::Mesh mesh;
        ibvr::baker::Status s = ibvr::baker::parseMesh(data, size, "fuzz", format, &mesh, limits);
        if (s.ok()) (void)ibvr::baker::checkClosedManifold(mesh, "fuzz");
    }
    return 0;
}
