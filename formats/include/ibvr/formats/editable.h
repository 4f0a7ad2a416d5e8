// ibvr/formats/editable.h: the META "editable" object of an editable asset (formats/SPEC.md §6.8):
// what a re-cut needs besides the stored ray slices, the UNclipped outer proxy. Its bytes are a
// little-endian blob (f64 x, y, z per vertex; u32 a, b, c per triangle; u8 flags per triangle),
// base64 in the JSON, written and read here byte by byte whatever the host's byte order.
// The parser is safe for untrusted input: counts are capped by AssetLimits before allocation, the
// base64 is strict, every index and position is checked; errors name the file and the field.
#pragma once

#include <ibvr/formats/asset.h>
#include <ibvr/formats/status.h>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ibvr::formats {

struct EditableProxy {
    std::vector<std::array<double, 3>> positions;
    std::vector<std::array<uint32_t, 3>> triangles;  // counter-clockwise seen from outside
    std::vector<uint8_t> face_flags;                 // one per triangle
    std::string metadata;                            // the proxy's provenance (one line of JSON)
    // The provenance's "clip" and "triangles" follow the clip planes of a re-cut (proxies the baker
    // built: iso, sphere); false keeps it as it is (user meshes).
    bool metadata_follows_clip = true;
};

// The "editable" object as one line of JSON (what the asset's META holds under "editable").
std::string encodeEditableMetadata(const EditableProxy& proxy);

// Reads META "editable" from the asset's whole metadata text. `name` (the asset) prefixes messages.
// Does not check that the mesh is closed: the baker's caller does (it owns the mesh checks).
Status parseEditableMetadata(std::string_view metadata_json, const std::string& name, EditableProxy* out,
                             const AssetLimits& limits = {});

}  // namespace ibvr::formats
