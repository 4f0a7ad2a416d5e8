// ibvr/baker/mesh_io.h: reading user proxy meshes (PLY ascii/binary, OBJ, OFF) and writing the
// baker's proxy as binary little-endian PLY.
//
// Readers are safe for untrusted input: every count is checked against MeshLimits before anything
// is allocated, every read is bounds-checked by subtraction, and every failure names the file, the
// field and the problem. Polygons are triangulated as fans; the result is NOT validated here (call
// checkClosedManifold, or loadUserProxy in proxy.h which does).
//
// The writer produces deterministic bytes (no timestamps) and writes atomically
// (formats::writeFileAtomic), so a failed write leaves the previous file or none.
#pragma once

#include <ibvr/baker/mesh.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace ibvr::baker {

struct MeshLimits {
    uint64_t max_file_bytes = 1ull << 31;  // 2 GiB
    uint64_t max_vertices = 1ull << 24;    // 16 Mi
    uint64_t max_faces = 1ull << 24;       // polygons in the file
    uint64_t max_triangles = 1ull << 25;   // after fan triangulation
    uint32_t max_face_vertices = 256;      // corners of one polygon
    uint32_t max_properties = 64;          // per PLY element
};

enum class MeshFileFormat { Auto, Ply, Obj, Off };

// Parses a mesh from memory. Auto picks by magic ("ply", "OFF"/"COFF"/"NOFF"...), else OBJ.
Status parseMesh(const uint8_t* data, size_t size, const std::string& name, MeshFileFormat format, Mesh* out,
                 const MeshLimits& limits = {});
// Reads a file (format from the extension, else by magic).
Status readMesh(const std::string& path, Mesh* out, const MeshLimits& limits = {});

// Binary little-endian PLY: vertex (float64 x y z), face (uchar count, uint32 indices, uchar flags).
// Doubles keep the staged pipeline (proxy -> PLY -> keyviews/pack) bit-identical to the one-shot bake.
std::string encodePly(const Mesh& mesh);
Status writePly(const std::string& path, const Mesh& mesh);

}  // namespace ibvr::baker
