// baker/src/bake/bake_records.h: what a bake records about itself: the provenance of its ray slices
// (views.json "metadata", and through keyviews the asset's) and the fingerprint of its parts
// (part.h headers, which merge compares). Internal to the baker (bake.cpp).
#pragma once

#include <ibvr/baker/bake.h>
#include <ibvr/baker/transfer_function.h>
#include <ibvr/baker/volume.h>

#include <string>

namespace ibvr::baker {

// A proxy the bake builds itself ("sphere", "iso", or empty: the default) rather than reads from a file.
inline bool isBuiltProxySpec(const std::string& spec) { return spec == "iso" || spec.empty() || spec == "sphere"; }

// Provenance of the bake's ray slices: the volume, the resolved TF, the views, slices, step, and the
// shading, supersampling and downsampling where used.
std::string sliceMetadata(const BakeParams& p, const VolumeInfo& volume, const TransferFunction& tf);

// What the bytes of a bake depend on, for part headers (part.h): the volume's facts (not its path or
// modification time, so copies on different machines agree), the resolved transfer function and
// every option but the thread count. A proxy file is named by kind only, for the same reason: its
// content reaches the part as the shared proxy section, which merge compares byte for byte.
std::string bakeFingerprint(const BakeParams& p, const VolumeInfo& volume, const TransferFunction& tf);

}  // namespace ibvr::baker
