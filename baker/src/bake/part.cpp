// baker/src/bake/part.cpp: the part file of a sharded bake and the merge (part.h). Hand-written: a
// flat list of zstd frames with a JSON header, read with bounds checks against its own bytes.
#include <ibvr/baker/part.h>

#include "../common/metadata_json.h"
#include "depth_from_views.h"

#include <ibvr/formats/asset_reader.h>
#include <ibvr/formats/file_read.h>
#include <ibvr/formats/file_write.h>
#include <ibvr/formats/olf_layout.h>

#include <zstd.h>

#include <algorithm>
#include <cstring>
#include <map>

namespace ibvr::baker {

namespace {

using formats::CompressedSection;
using nlohmann::json;

constexpr char kMagic[8] = {'I', 'B', 'V', 'R', 'P', 'A', 'R', 'T'};
constexpr uint32_t kVersion = 1;
constexpr size_t kFixedHeader = 8 + 4 * 4 + 8;
constexpr size_t kSectionHeader = 4 * 4 + 8 * 2;
constexpr uint64_t kMaxHeaderBytes = 1u << 20;
constexpr uint32_t kMaxShards = 1u << 16;

void putU32(std::vector<uint8_t>* out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out->push_back(uint8_t(v >> (8 * i)));
}
void putU64(std::vector<uint8_t>* out, uint64_t v) {
    for (int i = 0; i < 8; ++i) out->push_back(uint8_t(v >> (8 * i)));
}
uint32_t getU32(const uint8_t* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}
uint64_t getU64(const uint8_t* p) { return uint64_t(getU32(p)) | uint64_t(getU32(p + 4)) << 32; }

bool isShared(uint32_t type) {
    return type == formats::layout::kTypeMetadata || type == formats::layout::kTypeCameras ||
           type == formats::layout::kTypeProxy || type == formats::layout::kTypeBsp;
}

std::string label(const CompressedSection& s) {
    char fourcc[5] = {char(s.type), char(s.type >> 8), char(s.type >> 16), char(s.type >> 24), 0};
    for (int i = 0; i < 4; ++i)
        if (fourcc[i] < 32 || fourcc[i] > 126) fourcc[i] = '?';
    return std::string("section '") + fourcc + "' " + std::to_string(s.index);
}

// The first top-level field in which two headers differ (for a message that says which option).
std::string differingField(const std::string& a, const std::string& b) {
    json ja, jb;
    if (!detail::parseUntrusted(a, &ja) || !detail::parseUntrusted(b, &jb) || !ja.is_object() || !jb.is_object())
        return "header";
    for (auto it = ja.begin(); it != ja.end(); ++it)
        if (!jb.contains(it.key()) || jb[it.key()] != it.value()) return it.key();
    for (auto it = jb.begin(); it != jb.end(); ++it)
        if (!ja.contains(it.key())) return it.key();
    return "header";
}

// The decoded visibility payload of one part: header fields and bits.
struct VisibilityBits {
    uint32_t vertices = 0, views = 0, words = 0;
    std::vector<uint64_t> bits;
};

Status decodeVisibility(const CompressedSection& s, const std::string& name, const formats::AssetLimits& limits,
                        VisibilityBits* out) {
    const std::string where = name + ": " + label(s) + " (visibility): ";
    if (s.decoded_size < 16 || s.decoded_size > limits.max_section_bytes ||
        ZSTD_getFrameContentSize(s.frame.data(), s.frame.size()) != s.decoded_size)
        return Status::error(where + "decoded size " + std::to_string(s.decoded_size) +
                             " out of range or not the frame's");
    std::vector<uint8_t> raw(size_t(s.decoded_size));
    const size_t r = ZSTD_decompress(raw.data(), raw.size(), s.frame.data(), s.frame.size());
    if (ZSTD_isError(r) || r != raw.size()) return Status::error(where + "frame does not decode to its size");
    out->vertices = getU32(raw.data());
    out->views = getU32(raw.data() + 4);
    out->words = getU32(raw.data() + 8);
    if (out->words != (out->views + 63) / 64 || raw.size() != 16 + uint64_t(out->vertices) * out->words * 8)
        return Status::error(where + "words_per_vertex or size inconsistent with its counts");
    out->bits.resize(size_t(out->vertices) * out->words);
    for (size_t i = 0; i < out->bits.size(); ++i) out->bits[i] = getU64(raw.data() + 16 + 8 * i);
    return Status::success();
}

// The parts are the N different shards of one bake: `owner[k]` is the index of shard k's part.
Status checkShards(const std::vector<BakePart>& parts, const std::vector<std::string>& names,
                   std::vector<int64_t>* owner) {
    if (parts.empty()) return Status::error("merge: no parts given");
    if (names.size() != parts.size()) return Status::error("merge: a name for each part is needed");
    const uint32_t n = parts[0].shard.count;
    owner->assign(n, -1);
    for (size_t i = 0; i < parts.size(); ++i) {
        const BakePart& p = parts[i];
        if (p.shard.count != n)
            return Status::error(names[i] + ": shard: part of a bake in " + std::to_string(p.shard.count) +
                                 " shards, but " + names[0] + " is one of " + std::to_string(n));
        if (p.header != parts[0].header)
            return Status::error(names[i] + ": " + differingField(p.header, parts[0].header) + ": differs from " +
                                 names[0] + " (parts of different bakes or options)");
        int64_t& o = (*owner)[p.shard.index];
        if (o >= 0)
            return Status::error(names[i] + ": shard: " + std::to_string(p.shard.index) + "/" + std::to_string(n) +
                                 " given twice (also " + names[size_t(o)] + ")");
        o = int64_t(i);
    }
    for (uint32_t k = 0; k < n; ++k)
        if ((*owner)[k] < 0)
            return Status::error("merge: shard " + std::to_string(k) + "/" + std::to_string(n) +
                                 " is missing (give all " + std::to_string(n) + " parts)");
    return Status::success();
}

// Every decodable part of the merged bytes, decoded once: the reader's checks are the writer's.
Status checkMerged(const std::vector<uint8_t>& bytes, const formats::AssetLimits& limits) {
    formats::AssetReader reader;
    if (Status s = reader.openMemory(bytes.data(), bytes.size(), "merged asset", limits); !s.ok()) return s;
    if (Status s = reader.verify(); !s.ok()) return s;
    formats::KeyViewImage k;
    formats::RaySliceView r;
    for (uint32_t v = 0; v < reader.keyViewCount(); ++v) {
        if (Status s = reader.decodeKeyView(v, &k); !s.ok()) return s;
        if (reader.hasRaySlices())
            if (Status s = reader.decodeRaySlices(v, &r); !s.ok()) return s;
    }
    return Status::success();
}

}  // namespace

Status parseShardSpec(const std::string& text, ShardSpec* out) {
    const size_t slash = text.find('/');
    auto number = [](const std::string& t, uint32_t* v) {
        if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) return false;
        *v = uint32_t(std::stoul(t));
        return true;
    };
    ShardSpec s;
    if (slash == std::string::npos || !number(text.substr(0, slash), &s.index) ||
        !number(text.substr(slash + 1), &s.count) || s.count == 0 || s.count > kMaxShards || s.index >= s.count)
        return Status::paramError(
            "shard", "shard: expected K/N with 0 <= K < N <= " + std::to_string(kMaxShards) + ", got '" + text + "'");
    *out = s;
    return Status::success();
}

Status encodePart(const BakePart& part, std::vector<uint8_t>* out) {
    size_t total = kFixedHeader + part.header.size() + 8;
    for (const CompressedSection& s : part.sections) total += kSectionHeader + s.frame.size();
    out->clear();
    out->reserve(total);
    for (char c : kMagic) out->push_back(uint8_t(c));
    putU32(out, kVersion);
    putU32(out, part.shard.index);
    putU32(out, part.shard.count);
    putU32(out, uint32_t(part.sections.size()));
    putU64(out, part.header.size());
    out->insert(out->end(), part.header.begin(), part.header.end());
    for (const CompressedSection& s : part.sections) {
        putU32(out, s.type);
        putU32(out, s.index);
        putU32(out, s.flags);
        putU32(out, 0);
        putU64(out, s.decoded_size);
        putU64(out, s.frame.size());
        out->insert(out->end(), s.frame.begin(), s.frame.end());
    }
    putU64(out, formats::checksumXxh64(out->data(), out->size()));
    return Status::success();
}

Status decodePart(const uint8_t* data, size_t size, const std::string& name, BakePart* out) {
    *out = BakePart{};
    auto fail = [&](const std::string& field, const std::string& what) {
        return Status::error(name + ": " + field + ": " + what);
    };
    if (size < kFixedHeader + 8 || std::memcmp(data, kMagic, 8) != 0)
        return fail("identifier", "not an ibvr bake part (expected \"IBVRPART\")");
    if (formats::checksumXxh64(data, size - 8) != getU64(data + size - 8))
        return fail("checksum", "does not match the part's bytes (damaged or truncated)");
    const uint32_t version = getU32(data + 8);
    if (version != kVersion) return fail("version", std::to_string(version) + " is not supported (1)");
    out->shard.index = getU32(data + 12);
    out->shard.count = getU32(data + 16);
    if (out->shard.count == 0 || out->shard.count > kMaxShards || out->shard.index >= out->shard.count)
        return fail("shard", std::to_string(out->shard.index) + "/" + std::to_string(out->shard.count) +
                                 " is not a shard K/N with K < N <= " + std::to_string(kMaxShards));
    const uint32_t count = getU32(data + 20);
    if (count > formats::AssetLimits{}.max_sections) return fail("section_count", "exceeds the asset limit");
    const uint64_t header_size = getU64(data + 24);
    const size_t end = size - 8;
    size_t at = kFixedHeader;
    if (header_size > kMaxHeaderBytes || header_size > end - at) return fail("header_size", "out of range");
    out->header.assign(reinterpret_cast<const char*>(data + at), size_t(header_size));
    at += size_t(header_size);
    json header;
    if (!detail::parseUntrusted(out->header, &header) || !header.is_object())
        return fail("header", "not a JSON object");
    out->sections.reserve(std::min<size_t>(count, (end - at) / kSectionHeader + 1));
    for (uint32_t i = 0; i < count; ++i) {
        const std::string field = "sections[" + std::to_string(i) + "]";
        if (end - at < kSectionHeader) return fail(field, "truncated");
        CompressedSection s;
        s.type = getU32(data + at);
        s.index = getU32(data + at + 4);
        s.flags = getU32(data + at + 8);
        s.decoded_size = getU64(data + at + 16);
        const uint64_t frame_size = getU64(data + at + 24);
        at += kSectionHeader;
        if (frame_size > end - at)
            return fail(field, "frame_size " + std::to_string(frame_size) + " runs past the end");
        s.frame.assign(data + at, data + at + frame_size);
        at += size_t(frame_size);
        out->sections.push_back(std::move(s));
    }
    if (at != end) return fail("size", std::to_string(end - at) + " bytes after the last section");
    return Status::success();
}

Status writePart(const std::string& path, const BakePart& part) {
    std::vector<uint8_t> bytes;
    if (Status s = encodePart(part, &bytes); !s.ok()) return s;
    return formats::writeFileAtomic(path, bytes.data(), bytes.size());
}

Status readPart(const std::string& path, BakePart* out) {
    std::vector<uint8_t> bytes;
    // A part holds at most an asset's worth of frames.
    if (Status s = formats::readFileCapped(path, formats::AssetLimits{}.max_file_bytes, &bytes); !s.ok()) return s;
    return decodePart(bytes.data(), bytes.size(), path, out);
}

Status mergeParts(const std::vector<BakePart>& parts, const std::vector<std::string>& names,
                  std::vector<uint8_t>* asset, const formats::AssetLimits& limits, MergeViews views,
                  MergeReport* report, const MergeOptions& options) {
    asset->clear();
    if (report) *report = MergeReport{};
    std::vector<int64_t> owner;
    if (Status s = checkShards(parts, names, &owner); !s.ok()) return s;
    const uint32_t n = parts[0].shard.count;
    json header;
    detail::parseUntrusted(parts[0].header, &header);
    const int level =
        header.contains("zstd_level") && header["zstd_level"].is_number_integer() ? header["zstd_level"].get<int>() : 0;

    // Shared sections from shard 0, the same bytes in every part; the views' sections by index.
    const BakePart& first = parts[size_t(owner[0])];
    const std::string& first_name = names[size_t(owner[0])];
    std::vector<const CompressedSection*> shared;
    for (const CompressedSection& s : first.sections)
        if (isShared(s.type)) shared.push_back(&s);
    VisibilityBits vis;
    std::map<uint32_t, const CompressedSection*> key_views, ray_slices;
    for (uint32_t k = 0; k < n; ++k) {
        const BakePart& p = parts[size_t(owner[k])];
        const std::string& name = names[size_t(owner[k])];
        size_t shared_seen = 0;
        bool have_vis = false;
        for (const CompressedSection& s : p.sections) {
            if (isShared(s.type)) {
                if (shared_seen >= shared.size() || shared[shared_seen]->type != s.type ||
                    shared[shared_seen]->frame != s.frame || shared[shared_seen]->decoded_size != s.decoded_size)
                    return Status::error(name + ": " + label(s) + ": differs from " + first_name +
                                         " (parts of different bakes)");
                ++shared_seen;
            } else if (s.type == formats::layout::kTypeVisibility) {
                if (have_vis) return Status::error(name + ": " + label(s) + ": a second visibility section");
                have_vis = true;
                VisibilityBits mine;
                if (Status st = decodeVisibility(s, name, limits, &mine); !st.ok()) return st;
                if (k == 0) {
                    vis = std::move(mine);
                    continue;
                }
                if (mine.vertices != vis.vertices || mine.views != vis.views)
                    return Status::error(name + ": " + label(s) + ": counts differ from " + first_name);
                for (size_t w = 0; w < vis.bits.size(); ++w) vis.bits[w] |= mine.bits[w];
            } else if (s.type == formats::layout::kTypeKeyView || s.type == formats::layout::kTypeRaySlices) {
                auto& by_index = s.type == formats::layout::kTypeKeyView ? key_views : ray_slices;
                if (views == MergeViews::Owner && s.index % n != k)
                    return Status::error(name + ": " + label(s) + ": view " + std::to_string(s.index) +
                                         " belongs to shard " + std::to_string(s.index % n) + ", not " +
                                         std::to_string(k));
                const auto [at, fresh] = by_index.emplace(s.index, &s);
                if (!fresh && (views == MergeViews::Owner || at->second->frame != s.frame))
                    return Status::error(
                        name + ": " + label(s) +
                        (views == MergeViews::Owner ? ": given twice" : ": given twice with different bytes"));
            } else {
                return Status::error(name + ": " + label(s) + ": unknown section type");
            }
        }
        // A balanced job's parts carry the shared sections and the visibility on shard 0 only.
        const bool views_only = views == MergeViews::AnyShard && k != 0 && shared_seen == 0 && !have_vis;
        if ((shared_seen != shared.size() || !have_vis) && !views_only)
            return Status::error(name + ": sections: the part lacks shared or visibility sections");
    }
    // Every view once, from its owner; ray slices for none or all.
    for (uint32_t v = 0; v < vis.views; ++v)
        if (!key_views.count(v))
            return Status::error(views == MergeViews::Owner
                                     ? names[size_t(owner[v % n])] + ": key view " + std::to_string(v) + ": missing"
                                     : "merge: key view " + std::to_string(v) + ": in no part");
    if (key_views.size() != vis.views)
        return Status::error("merge: key views: " + std::to_string(key_views.size()) + " for " +
                             std::to_string(vis.views) + " views");
    if (!ray_slices.empty() && ray_slices.size() != vis.views)
        return Status::error("merge: ray slices: " + std::to_string(ray_slices.size()) + " for " +
                             std::to_string(vis.views) + " views (need none or all)");

    formats::Visibility merged;
    merged.view_count = vis.views;
    merged.words_per_vertex = vis.words;
    merged.bits.assign(vis.bits.begin(), vis.bits.end());
    CompressedSection vis_section;
    if (Status s = formats::compressSection(formats::layout::kTypeVisibility, 0, formats::layout::kFlagCritical,
                                            formats::visibilityPayload(merged, vis.vertices), level, &vis_section);
        !s.ok())
        return Status::error(first_name + ": zstd_level: " + s.message);
    std::vector<CompressedSection> sections;
    sections.reserve(shared.size() + 1 + key_views.size() + ray_slices.size());
    for (const CompressedSection* s : shared) {
        if (s->type == formats::layout::kTypeBsp) sections.push_back(vis_section);  // file order: ... visibility, bsp
        sections.push_back(*s);
    }
    for (const auto& [index, s] : key_views) sections.push_back(*s);
    for (const auto& [index, s] : ray_slices) sections.push_back(*s);
    DepthFromViewsParams dp;
    dp.threads = options.threads;
    dp.progress = options.progress;
    DepthFromViewsOutcome refined;
    if (Status s = finishDepthFromViews(&sections, level, limits, "merged asset", dp, &refined); !s.ok())
        return Status::error("merge: the parts do not make a valid asset: " + s.message);
    if (report) {
        report->depth_from_views = refined.applied;
        report->depth_texels_moved = refined.texels_moved;
        report->seconds_depth = refined.seconds;
    }
    if (Status s = formats::layoutAsset(sections, asset); !s.ok()) return s;
    if (Status s = checkMerged(*asset, limits); !s.ok()) {
        asset->clear();
        return Status::error("merge: the parts do not make a valid asset: " + s.message);
    }
    return Status::success();
}

}  // namespace ibvr::baker
