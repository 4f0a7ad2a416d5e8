// baker/src/proxy/proxy_file.cpp: proxies from and for files: user meshes, the provenance the baker
// records, the clip of an outer proxy that follows it, and the PLY round trip (proxy.h).
#include <ibvr/baker/proxy.h>

#include <ibvr/baker/mesh_io.h>

#include "../common/metadata_json.h"

namespace ibvr::baker {

using detail::clipJson;
using nlohmann::json;

Status loadProxyFile(const std::string& path, Mesh* out) {
    Mesh mesh;
    if (Status s = readMesh(path, &mesh); !s.ok()) return s;
    compactVertices(&mesh);
    if (signedVolume(mesh) < 0) flipOrientation(&mesh);
    if (Status s = checkClosedManifold(mesh, path); !s.ok()) return s;
    *out = std::move(mesh);
    return Status::success();
}

std::string proxyMetadata(const std::string& kind, const VolumeInfo& volume, const TransferFunction& tf,
                          const ProxyParams& params, const ProxyReport& report) {
    json j{{"kind", kind},
           {"volume", detail::volumeJson(volume)},
           {"tf", tf.name},
           {"iso", report.iso},
           {"opacity_threshold", params.opacity_threshold},
           {"faces_target", params.faces},
           {"alpha_voxels", params.alpha_voxels},
           {"alpha", report.alpha},
           {"offset", report.offset},
           {"clip", clipJson(params.clip)},
           {"triangles", report.final_triangles}};
    // Only proxies contoured on the coarse grid say so (finer ones keep their bytes from before it).
    if (report.coarse_block != std::array<int64_t, 3>{1, 1, 1}) j["coarse_block"] = report.coarse_block;
    return j.dump();
}

formats::Status cutOuterProxy(const Mesh& outer, const std::vector<std::array<double, 4>>& planes,
                              bool metadata_follows_clip, Mesh* out) {
    Mesh m = outer;
    if (formats::Status s = clipMesh(&m, planes); !s.ok()) return s;
    m.metadata = outer.metadata;  // clipMesh rebuilds the mesh from CGAL's, without the provenance
    if (formats::Status s = checkClosedManifold(m, "proxy"); !s.ok()) return s;
    if (metadata_follows_clip && !m.metadata.empty()) {
        json j;
        if (detail::parseUntrusted(m.metadata, &j) && j.is_object()) {
            j["clip"] = clipJson(planes);
            j["triangles"] = m.triangles.size();
            m.metadata = j.dump();
        }
    }
    *out = std::move(m);
    return formats::Status::success();
}

Status roundTripThroughPly(Mesh* proxy, uint64_t* ply_bytes) {
    const std::string ply = encodePly(*proxy);
    if (ply_bytes) *ply_bytes = ply.size();
    Mesh reread;
    if (Status s =
            parseMesh(reinterpret_cast<const uint8_t*>(ply.data()), ply.size(), "proxy", MeshFileFormat::Ply, &reread);
        !s.ok())
        return s;
    compactVertices(&reread);
    if (Status s = checkClosedManifold(reread, "proxy"); !s.ok()) return s;
    *proxy = std::move(reread);
    return Status::success();
}

}  // namespace ibvr::baker
