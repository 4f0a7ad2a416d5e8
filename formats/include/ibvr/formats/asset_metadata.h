// ibvr/formats/asset_metadata.h: what tools read from an asset's META JSON (formats/SPEC.md §6.1)
// besides showing it: the volume's box, from which view-set specs (`--views rings:...`) place their
// cameras. Safe for untrusted text (size is the caller's; nesting is capped).
#pragma once

#include <ibvr/formats/view_box.h>

#include <string_view>

namespace ibvr::formats {

// The box of the first object named "volume" (searched at most 8 levels deep) that has either
// "box_min" and "box_max", or "dims", "spacing" and "origin" (box = [origin, origin + (dims-1) *
// spacing], the contract's node-centred convention). False when there is none or the text is not
// JSON.
bool findVolumeBox(std::string_view metadata_json, ViewBox* out);

}  // namespace ibvr::formats
