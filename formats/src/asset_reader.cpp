// formats/src/asset_reader.cpp: the .olf reader (formats/SPEC.md), safe for untrusted input.
// Every size is checked against the bytes actually present (as subtractions, which cannot wrap) and
// against AssetLimits before anything is allocated; every decoded length must equal the recorded
// one; every error names the file, the section and the field. The section payloads are parsed in
// asset_sections.cpp.
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_createDCtx_advanced: a context on the reader's allocator
#include "asset_reader_impl.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>

namespace ibvr::formats {

using namespace detail;

namespace {

void* zstdAlloc(void* opaque, size_t size) { return static_cast<const Allocator*>(opaque)->allocate(size, 16); }
void zstdFree(void* opaque, void* p) { static_cast<const Allocator*>(opaque)->deallocate(p); }

}  // namespace

Status AssetReader::Impl::readAt(uint64_t offset, size_t n, uint8_t* dst, const std::string& where) const {
    if (whole()) {
        if (offset > bytes.size() || n > bytes.size() - offset)
            return err(where, "bytes " + std::to_string(offset) + "+" + std::to_string(n) + " are past the end");
        if (n) std::memcpy(dst, bytes.data() + offset, n);
        return Status::success();
    }
    if (source.read) {
        if (offset > file_size || n > file_size - offset)
            return err(where, "bytes " + std::to_string(offset) + "+" + std::to_string(n) + " are past the end");
        switch (n ? source.read(source.user, offset, n, dst) : ByteSource::Read::kOk) {
            case ByteSource::Read::kOk: return Status::success();
            case ByteSource::Read::kPending:
                return Status::notLoaded(label() + ": " + where + ": bytes " + std::to_string(offset) + "+" +
                                         std::to_string(n) + " are not loaded yet");
            default: return err(where, "reading bytes " + std::to_string(offset) + "+" + std::to_string(n) + " failed");
        }
    }
    if (Status s = readPiece(fd, offset, n, dst); !s.ok()) return err(where, s.message);
    return Status::success();
}

Status AssetReader::Impl::frameBytes(const Entry& e, const uint8_t** p) const {
    if (whole()) {
        *p = bytes.data() + e.offset;  // parseHeaderAndTable checked the bounds
        return Status::success();
    }
    // The frame and the padding after it (to the next multiple of 64, which the table's checks
    // keep inside the file), checked here as an open checks the padding of a memory source.
    const std::string label = "section '" + sectionLabel(e.type, e.index) + "'";
    const uint64_t end = e.offset + e.stored_size;
    frame_buf.resize(size_t(alignUp(end) - e.offset));
    if (Status s = readAt(e.offset, frame_buf.size(), frame_buf.data(), label); !s.ok()) return s;
    for (uint64_t k = end; k < alignUp(end); ++k)
        if (frame_buf[size_t(k - e.offset)] != 0)
            return err("padding after " + label, "byte " + std::to_string(k) + " is not zero");
    *p = frame_buf.data();
    return Status::success();
}

Status AssetReader::Impl::parseHeaderAndTable() {
    const uint64_t size = file_size;
    if (size < kHeaderSize)
        return err("header", "file has " + std::to_string(size) + " bytes, less than the 64-byte header (truncated)");
    if (!whole()) {
        bytes.resize(kHeaderSize);
        if (Status s = readAt(0, kHeaderSize, bytes.data(), "header"); !s.ok()) return s;
    }
    const uint8_t* b = bytes.data();
    for (size_t i = 0; i < sizeof(kIdentifier); ++i) {
        if (b[i] != kIdentifier[i]) {
            // Bytes 7..11 are the ones that text-mode and 7-bit transfers damage.
            const char* why = i == 0 || i == 7 ? " (high bit stripped by a 7-bit transfer?)"
                              : i >= 8         ? " (line endings converted by a text-mode transfer?)"
                                               : "";
            return err("header", "field 'identifier': byte " + std::to_string(i) +
                                     " differs; not an .olf asset or damaged in transfer" + why);
        }
    }
    major = loadU16(b + kHdrMajor);
    minor = loadU16(b + kHdrMinor);
    if (major != kMajorVersion)
        return err("header", "field 'major_version': " + std::to_string(major) +
                                 " is not supported (this reader reads " + std::to_string(kMajorVersion) + ".x" +
                                 (major > kMajorVersion ? "; the asset needs a newer reader)" : ")"));
    const uint64_t header_checksum = loadU64(b + kHdrChecksum);
    if (xxh64(b, kHdrChecksum) != header_checksum)
        return err("header", "field 'header_checksum': " + hex64(header_checksum) + " does not match the header bytes");
    const uint64_t recorded = loadU64(b + kHdrFileSize);
    if (recorded > limits.max_file_bytes) return err("header", overLimit("file_size", recorded, limits.max_file_bytes));
    if (recorded != size)
        return err("header", "field 'file_size': records " + std::to_string(recorded) + " bytes but the file has " +
                                 std::to_string(size) + (size < recorded ? " (truncated)" : " (trailing bytes)"));
    const uint32_t count = loadU32(b + kHdrSectionCount);
    if (count > limits.max_sections) return err("header", overLimit("section_count", count, limits.max_sections));
    const uint32_t entry_size = loadU32(b + kHdrEntrySize);
    if (entry_size != kEntrySize)
        return err("header",
                   "field 'table_entry_size': " + std::to_string(entry_size) + " is not " + std::to_string(kEntrySize));
    const uint64_t table_size = uint64_t(count) * kEntrySize;
    if (table_size > size - kHeaderSize)
        return err("section table",
                   "field 'section_count': " + std::to_string(count) + " entries do not fit in the file");
    if (!whole()) {
        bytes.resize(size_t(kHeaderSize + table_size));
        if (Status s = readAt(kHeaderSize, size_t(table_size), bytes.data() + kHeaderSize, "section table"); !s.ok())
            return s;
        b = bytes.data();
    }
    const uint64_t table_checksum = loadU64(b + kHdrTableChecksum);
    if (xxh64(b + kHeaderSize, size_t(table_size)) != table_checksum)
        return err("section table",
                   "field 'table_checksum': " + hex64(table_checksum) + " does not match the table bytes");

    entries.resize(count);
    uint64_t prev_end = kHeaderSize + table_size;
    // Labels for messages, built only when one is needed.
    auto labelOf = [&](uint32_t i) {
        return i == 0 ? std::string("section table")
                      : "section '" + sectionLabel(entries[i - 1].type, entries[i - 1].index) + "'";
    };
    for (uint32_t i = 0; i < count; ++i) {
        const uint8_t* p = b + kHeaderSize + uint64_t(i) * kEntrySize;
        Entry& e = entries[i];
        e.type = loadU32(p + kEntType);
        e.flags = loadU32(p + kEntFlags);
        e.offset = loadU64(p + kEntOffset);
        e.stored_size = loadU64(p + kEntStoredSize);
        e.decoded_size = loadU64(p + kEntDecodedSize);
        e.checksum = loadU64(p + kEntChecksum);
        e.index = loadU32(p + kEntIndex);
        auto where = [&] {
            return "section table entry " + std::to_string(i) + " ('" + sectionLabel(e.type, e.index) + "')";
        };
        const auto prev_label = [&] { return labelOf(i); };
        if (e.offset < prev_end)
            return err(where(), "field 'offset': " + std::to_string(e.offset) + " overlaps " + prev_label() +
                                    " (which ends at " + std::to_string(prev_end) + ")");
        if (e.offset % kAlignment != 0)
            return err(where(), "field 'offset': " + std::to_string(e.offset) + " is not a multiple of 64");
        if (e.offset != alignUp(prev_end))
            return err(where(), "field 'offset': " + std::to_string(e.offset) + " leaves a gap after " + prev_label() +
                                    " (expected " + std::to_string(alignUp(prev_end)) + ")");
        if (e.offset > size)
            return err(where(), "field 'offset': " + std::to_string(e.offset) + " is past the end of the file (" +
                                    std::to_string(size) + " bytes)");
        if (e.stored_size > size - e.offset)
            return err(where(), "field 'stored_size': " + std::to_string(e.stored_size) + " at offset " +
                                    std::to_string(e.offset) + " runs past the end of the file (" +
                                    std::to_string(size) + " bytes)");
        if (e.decoded_size > limits.max_section_bytes)
            return err(where(), overLimit("decoded_size", e.decoded_size, limits.max_section_bytes));
        // Padding is checked here when the bytes are at hand, else with the frame before it when
        // that is read (frameBytes).
        if (whole())
            for (uint64_t k = prev_end; k < e.offset; ++k)
                if (b[k] != 0)
                    return err("padding after " + prev_label(), "byte " + std::to_string(k) + " is not zero");
        prev_end = e.offset + e.stored_size;
    }
    if (whole())
        for (uint64_t k = prev_end; k < size && k < alignUp(prev_end); ++k)
            if (b[k] != 0) return err("padding after " + labelOf(count), "byte " + std::to_string(k) + " is not zero");
    if (!whole()) {  // the padding after the table
        const uint64_t table_end = kHeaderSize + table_size;
        const uint64_t to = count ? entries[0].offset : alignUp(table_end);
        uint8_t pad[kAlignment];
        if (Status s = readAt(table_end, size_t(to - table_end), pad, "padding after section table"); !s.ok()) return s;
        for (uint64_t k = table_end; k < to; ++k)
            if (pad[k - table_end] != 0)
                return err("padding after section table", "byte " + std::to_string(k) + " is not zero");
    }
    if (alignUp(prev_end) != size)
        return err("header", "field 'file_size': " + std::to_string(size) + " is not the end of the last section (" +
                                 std::to_string(prev_end) + ") rounded up to 64 (trailing bytes)");
    return Status::success();
}

Status AssetReader::Impl::makeDctx(const Entry& e) const {
    if (dctx) return Status::success();
    const ZSTD_customMem mem = {zstdAlloc, zstdFree, const_cast<Allocator*>(&allocator)};
    dctx = ZSTD_createDCtx_advanced(mem);
    return dctx ? Status::success() : sectionErr(e, "payload: cannot create a zstd context");
}

Status AssetReader::Impl::decodeFrame(const Entry& e, Vector<uint8_t>* out) const {
    const uint8_t* p = nullptr;
    if (Status s = frameBytes(e, &p); !s.ok()) return s;
    const size_t n = size_t(e.stored_size);
    if (xxh64(p, n) != e.checksum)
        return sectionErr(e, "field 'checksum': " + hex64(e.checksum) + " does not match the stored bytes");
    if (n < 6 || loadU32(p) != kZstdMagic) return sectionErr(e, "payload: not a zstd frame (bad magic number)");
    const uint8_t descriptor = p[4];
    if (!(descriptor & 0x04)) return sectionErr(e, "payload: zstd frame has no content checksum");
    if (descriptor & 0x03) return sectionErr(e, "payload: zstd frame needs a dictionary");
    const unsigned long long content = ZSTD_getFrameContentSize(p, n);
    if (content == ZSTD_CONTENTSIZE_ERROR) return sectionErr(e, "payload: zstd frame header is invalid");
    if (content == ZSTD_CONTENTSIZE_UNKNOWN)
        return sectionErr(e, "payload: zstd frame does not record its content size");
    if (content != e.decoded_size)
        return sectionErr(e, "field 'decoded_size': " + std::to_string(e.decoded_size) +
                                 " differs from the zstd frame's content size " + std::to_string(content));
    const size_t frame_size = ZSTD_findFrameCompressedSize(p, n);
    if (ZSTD_isError(frame_size)) return sectionErr(e, std::string("payload: ") + ZSTD_getErrorName(frame_size));
    if (frame_size != n)
        return sectionErr(e, "field 'stored_size': " + std::to_string(n) + " but the zstd frame is " +
                                 std::to_string(frame_size) + " bytes");
    out->resize(size_t(e.decoded_size));
    if (Status s = makeDctx(e); !s.ok()) return s;
    const size_t r = ZSTD_decompressDCtx(dctx, out->data(), out->size(), p, n);
    if (ZSTD_isError(r)) {
        out->clear();
        return sectionErr(e, std::string("payload: zstd: ") + ZSTD_getErrorName(r));
    }
    if (r != e.decoded_size) {
        out->clear();
        return sectionErr(e, "field 'decoded_size': " + std::to_string(e.decoded_size) + " but " + std::to_string(r) +
                                 " bytes decoded");
    }
    return Status::success();
}

// ---- AssetReader --------------------------------------------------------------------------------

void AssetReader::ImplDeleter::operator()(Impl* impl) const {
    if (!impl) return;
    const Allocator allocator = impl->allocator;  // the Impl holds the allocator it lives on
    impl->~Impl();
    allocator.deallocate(impl);
}

const AssetReader::Impl& AssetReader::impl() const {
    static const Impl empty{Allocator{}};
    return m_impl ? *m_impl : empty;
}

void AssetReader::reset(const Allocator& allocator) {
    m_impl.reset();
    void* mem = allocator.allocate(sizeof(Impl), alignof(Impl));
    if (!mem) throw std::bad_alloc();
    m_impl.reset(new (mem) Impl(allocator));
}

AssetReader::AssetReader() { reset(Allocator{}); }
AssetReader::~AssetReader() = default;
AssetReader::AssetReader(AssetReader&&) noexcept = default;
AssetReader& AssetReader::operator=(AssetReader&&) noexcept = default;

// Everything after the header and table: the five small sections decoded and checked, the key views
// and ray slices indexed and bounds-checked against their cameras.
Status AssetReader::Impl::parseSections() {
    if (Status h = parseHeaderAndTable(); !h.ok()) return h;
    int64_t meta_at = kNone, cams_at = kNone, proxy_at = kNone, vis_at = kNone, bsp_at = kNone;
    for (size_t i = 0; i < entries.size(); ++i) {
        const Entry& e = entries[i];
        int64_t* single = e.type == kTypeMetadata     ? &meta_at
                          : e.type == kTypeCameras    ? &cams_at
                          : e.type == kTypeProxy      ? &proxy_at
                          : e.type == kTypeVisibility ? &vis_at
                          : e.type == kTypeBsp        ? &bsp_at
                                                      : nullptr;
        if (single) {
            if (*single != kNone) return sectionErr(e, "appears more than once");
            if (e.index != 0) return sectionErr(e, "field 'index': " + std::to_string(e.index) + " is not 0");
            *single = int64_t(i);
        } else if (e.type != kTypeKeyView && e.type != kTypeRaySlices) {
            if (e.flags & kFlagCritical)
                return sectionErr(e, "unknown critical section type; the asset needs a newer reader");
            // Unknown optional section: skipped (verify() still checks its bytes).
        }
    }
    const char* names[] = {"metadata", "cameras", "proxy", "visibility", "bsp"};
    const int64_t found[] = {meta_at, cams_at, proxy_at, vis_at, bsp_at};
    for (int k = 0; k < 5; ++k)
        if (found[k] == kNone) return err("section '" + std::string(names[k]) + "'", "missing");

    Vector<uint8_t> payload(ref<uint8_t>());
    if (Status d = decodeFrame(entries[size_t(meta_at)], &payload); !d.ok()) return d;
    metadata.assign(payload.begin(), payload.end());
    if (metadata.find('\0') != std::string::npos)
        return sectionErr(entries[size_t(meta_at)], "field 'text': contains a NUL byte");
    if (Status d = decodeFrame(entries[size_t(cams_at)], &payload); !d.ok()) return d;
    if (Status d = parseCameras(payload); !d.ok()) return d;
    if (Status d = decodeFrame(entries[size_t(proxy_at)], &payload); !d.ok()) return d;
    if (Status d = parseProxy(payload); !d.ok()) return d;
    if (Status d = decodeFrame(entries[size_t(vis_at)], &payload); !d.ok()) return d;
    if (Status d = parseVisibility(payload); !d.ok()) return d;
    if (Status d = decodeFrame(entries[size_t(bsp_at)], &payload); !d.ok()) return d;
    if (Status d = parseBsp(payload); !d.ok()) return d;

    const size_t views = cameras.size();
    key_view_entry.assign(views, kNone);
    ray_slice_entry.assign(views, kNone);
    size_t ray_slice_count = 0;
    for (size_t i = 0; i < entries.size(); ++i) {
        const Entry& e = entries[i];
        if (e.type != kTypeKeyView && e.type != kTypeRaySlices) continue;
        if (e.index >= views)
            return sectionErr(e, "field 'index': " + std::to_string(e.index) + " is not below the camera count " +
                                     std::to_string(views));
        Vector<int64_t>& slot = e.type == kTypeKeyView ? key_view_entry : ray_slice_entry;
        if (slot[e.index] != kNone) return sectionErr(e, "appears more than once");
        slot[e.index] = int64_t(i);
        const Camera& c = cameras[e.index];
        // The largest payload the camera allows; refuses huge frames before any allocation.
        const uint64_t cap =
            e.type == kTypeKeyView
                ? kKeyViewHeaderSize + filteredSize(c.width, c.height) + 8 + uint64_t(c.width) * c.height
                : kRaySlicesHeaderSize +
                      uint64_t(limits.max_slices_per_view) * (4 + 2 * filteredSize(c.width, c.height));
        if (e.decoded_size > cap)
            return sectionErr(e, "field 'decoded_size': " + std::to_string(e.decoded_size) + " exceeds the " +
                                     std::to_string(cap) + " bytes its camera allows");
        if (e.type == kTypeRaySlices) ++ray_slice_count;
    }
    for (size_t v = 0; v < views; ++v)
        if (key_view_entry[v] == kNone) return err("section 'key_view[" + std::to_string(v) + "]'", "missing");
    if (ray_slice_count != 0 && ray_slice_count != views)
        return err("section 'ray_slices'", "present for " + std::to_string(ray_slice_count) + " of " +
                                               std::to_string(views) + " views (need none or all)");
    if (ray_slice_count == 0) ray_slice_entry.clear();
    return Status::success();
}

Status AssetReader::open(std::string_view name, const AssetLimits& limits, const Allocator& allocator,
                         AttachSource attach, const void* context) {
    Status s = Status::success();
    try {
        reset(allocator);
        m_impl->name.assign(name.data(), name.size());
    } catch (const std::bad_alloc&) {
        return Status::error(std::string(name) + ": asset: out of memory");
    }
    Impl& m = *m_impl;
    m.limits = limits;
    try {
        s = attach(context, &m);
        if (s.ok()) s = m.parseSections();
    } catch (const std::bad_alloc&) {
        s = m.err("asset", "out of memory while decoding");
    }
    if (!s.ok()) {
        const std::string keep_name = m.label();
        reset(allocator);
        m_impl->name.assign(keep_name.data(), keep_name.size());
        return s;
    }
    m.open = true;
    return s;
}

Status AssetReader::openMemory(const uint8_t* data, size_t size, std::string_view name, const AssetLimits& limits,
                               const Allocator& allocator) {
    struct Source {
        const uint8_t* data;
        size_t size;
    } source{data, size};
    auto attach = [](const void* context, Impl* m) {
        const Source& src = *static_cast<const Source*>(context);
        if (uint64_t(src.size) > m->limits.max_file_bytes)
            return Status::error(m->label() + ": header: file size " + std::to_string(src.size) + " exceeds limit " +
                                 std::to_string(m->limits.max_file_bytes));
        m->bytes.assign(src.data, src.data + src.size);
        m->file_size = src.size;
        return Status::success();
    };
    return open(name, limits, allocator, attach, &source);
}

Status AssetReader::openFile(std::string_view path, const AssetLimits& limits, const Allocator& allocator) {
    auto attach = [](const void*, Impl* m) {
        if (Status s = openForPieces(m->name.c_str(), &m->fd, &m->file_size); !s.ok()) return s;
        if (m->file_size > m->limits.max_file_bytes)
            return Status::error(m->label() + ": header: file size " + std::to_string(m->file_size) +
                                 " exceeds limit " + std::to_string(m->limits.max_file_bytes));
        return Status::success();
    };
    return open(path, limits, allocator, attach, nullptr);
}

Status AssetReader::openSource(const ByteSource& source, std::string_view name, const AssetLimits& limits,
                               const Allocator& allocator) {
    if (!source.read) return Status::error(std::string(name) + ": asset: the source has no read function");
    auto attach = [](const void* context, Impl* m) {
        m->source = *static_cast<const ByteSource*>(context);
        m->file_size = m->source.size;
        if (m->file_size > m->limits.max_file_bytes)
            return Status::error(m->label() + ": header: file size " + std::to_string(m->file_size) +
                                 " exceeds limit " + std::to_string(m->limits.max_file_bytes));
        return Status::success();
    };
    return open(name, limits, allocator, attach, &source);
}

Status AssetReader::verify() const {
    const Impl& m = impl();
    if (!m.open) return m.notOpen();
    try {
        uint64_t prev_end = kHeaderSize + uint64_t(m.entries.size()) * kEntrySize;
        auto checkPadding = [&](uint64_t from, uint64_t to, const std::string& after) -> Status {
            uint8_t pad[kAlignment];  // the table's checks bound padding to less than 64 bytes
            if (to < from || to - from > sizeof pad)
                return m.err("padding after " + after, "spans " + std::to_string(to - from) + " bytes");
            if (Status s = m.readAt(from, size_t(to - from), pad, "padding after " + after); !s.ok()) return s;
            for (uint64_t i = from; i < to; ++i)
                if (pad[i - from] != 0)
                    return m.err("padding after " + after, "byte " + std::to_string(i) + " is not zero");
            return Status::success();
        };
        std::string prev_label = "section table";
        Vector<uint8_t> payload(m.ref<uint8_t>());
        for (const Entry& e : m.entries) {
            if (Status s = checkPadding(prev_end, e.offset, prev_label); !s.ok()) return s;
            // Decoding checks both the stored-bytes XXH64 and zstd's content checksum; key views and
            // ray slices are decoded (and their content checked) once, below.
            if (e.type != kTypeKeyView && e.type != kTypeRaySlices)
                if (Status s = m.decodeFrame(e, &payload); !s.ok()) return s;
            prev_end = e.offset + e.stored_size;
            prev_label = "section '" + sectionLabel(e.type, e.index) + "'";
        }
        if (Status s = checkPadding(prev_end, m.file_size, prev_label); !s.ok()) return s;
        // Content of the lazily decoded sections (row filters, crops, depths).
        KeyViewImage k(&m.allocator);
        bool first_signed = false;
        for (uint32_t v = 0; v < m.key_view_entry.size(); ++v) {
            if (Status s = m.decodeKeyView(v, &k, {}); !s.ok()) return s;
            if (v == 0) first_signed = k.signed_texels;
            if (Status s = m.checkSameSigning(v, k.signed_texels, first_signed); !s.ok()) return s;
        }
        RaySliceView r;
        for (uint32_t v = 0; v < m.ray_slice_entry.size(); ++v)
            if (Status s = m.decodeRaySlices(v, &r); !s.ok()) return s;
    } catch (const std::bad_alloc&) {
        return m.err("asset", "out of memory while verifying");
    }
    return Status::success();
}

uint32_t AssetReader::majorVersion() const { return impl().major; }
uint32_t AssetReader::minorVersion() const { return impl().minor; }
uint64_t AssetReader::fileSize() const { return impl().open ? impl().file_size : 0; }
std::string_view AssetReader::metadataJson() const { return {impl().metadata.data(), impl().metadata.size()}; }
const Vector<Camera>& AssetReader::cameras() const { return impl().cameras; }
const ProxyMesh& AssetReader::proxy() const { return impl().proxy; }
const Visibility& AssetReader::visibility() const { return impl().visibility; }
const Vector<BspNode>& AssetReader::bsp() const { return impl().bsp; }
uint32_t AssetReader::keyViewCount() const { return uint32_t(impl().key_view_entry.size()); }
bool AssetReader::hasRaySlices() const { return !impl().ray_slice_entry.empty(); }

std::vector<SectionInfo> AssetReader::sections() const {
    std::vector<SectionInfo> out;
    for (const Entry& e : impl().entries) {
        SectionInfo s;
        s.type = e.type;
        s.name = sectionLabel(e.type, e.index);
        s.critical = (e.flags & kFlagCritical) != 0;
        s.offset = e.offset;
        s.stored_size = e.stored_size;
        s.decoded_size = e.decoded_size;
        out.push_back(std::move(s));
    }
    return out;
}

Status AssetReader::decodeKeyView(uint32_t index, KeyViewImage* out, const KeyViewDecode& what) const {
    try {
        return impl().decodeKeyView(index, out, what);
    } catch (const std::bad_alloc&) {
        emptyKeyView(out);
        return impl().err("section 'key_view[" + std::to_string(index) + "]'", "out of memory");
    }
}

Status AssetReader::keyViewHeader(uint32_t index, KeyViewHeader* out) const {
    try {
        return impl().keyViewHeader(index, out);
    } catch (const std::bad_alloc&) {
        return impl().err("section 'key_view[" + std::to_string(index) + "]'", "out of memory");
    }
}

Status AssetReader::keyViewCrop(uint32_t index, uint32_t crop[4]) const {
    KeyViewHeader h;
    Status s = keyViewHeader(index, &h);
    if (s.ok()) std::copy(h.crop, h.crop + 4, crop);
    return s;
}

Status AssetReader::keyViewRange(uint32_t index, uint64_t* offset, uint64_t* size) const {
    const Impl& m = impl();
    if (!m.open) return m.notOpen();
    if (index >= m.key_view_entry.size())
        return m.err("section 'key_view'", "index " + std::to_string(index) + " is not below the view count " +
                                               std::to_string(m.key_view_entry.size()));
    const detail::Entry& e = m.entries[size_t(m.key_view_entry[index])];
    *offset = e.offset;
    *size = alignUp(e.offset + e.stored_size) - e.offset;
    return Status::success();
}

Status AssetReader::openPrefix(const uint8_t* data, size_t n, std::string_view name, uint64_t* need) {
    const std::string label(name);
    if (n < kHeaderSize) {
        *need = kHeaderSize;
        return Status::success();
    }
    for (size_t i = 0; i < sizeof(kIdentifier); ++i)
        if (data[i] != kIdentifier[i])
            return Status::error(label + ": header: field 'identifier': byte " + std::to_string(i) +
                                 " differs; not an .olf asset");
    if (xxh64(data, kHdrChecksum) != loadU64(data + kHdrChecksum))
        return Status::error(label + ": header: field 'header_checksum': does not match the header bytes");
    const uint32_t count = loadU32(data + kHdrSectionCount);
    if (loadU32(data + kHdrEntrySize) != kEntrySize)
        return Status::error(label + ": header: field 'table_entry_size': is not " + std::to_string(kEntrySize));
    const uint64_t table_end = kHeaderSize + uint64_t(count) * kEntrySize;
    if (count > AssetLimits{}.max_sections)
        return Status::error(label + ": header: field 'section_count': " + std::to_string(count) + " exceeds the cap");
    // The table and the padding after it, up to the first section (or the next multiple of 64).
    if (n < alignUp(table_end)) {
        *need = alignUp(table_end);
        return Status::success();
    }
    if (xxh64(data + kHeaderSize, size_t(table_end - kHeaderSize)) != loadU64(data + kHdrTableChecksum))
        return Status::error(label + ": section table: field 'table_checksum': does not match the table bytes");
    uint64_t end = alignUp(table_end);
    for (uint32_t i = 0; i < count; ++i) {
        const uint8_t* p = data + kHeaderSize + uint64_t(i) * kEntrySize;
        const uint32_t type = loadU32(p + kEntType);
        const uint64_t offset = loadU64(p + kEntOffset), stored = loadU64(p + kEntStoredSize);
        if (offset > (uint64_t(1) << 62) || stored > (uint64_t(1) << 62))
            return Status::error(label + ": section table entry " + std::to_string(i) +
                                 ": field 'offset': out of range");
        if (type == kTypeRaySlices) continue;
        if (type == kTypeKeyView) {
            // The probe of depth planes reads key view 0's header from its frame's start.
            if (loadU32(p + kEntIndex) == 0) end = std::max(end, std::min(alignUp(offset + stored), offset + 256));
            continue;
        }
        end = std::max(end, alignUp(offset + stored));
    }
    *need = end;
    return Status::success();
}

Status AssetReader::reserveKeyViewDecode() const {
    const Impl& m = impl();
    if (!m.open) return m.notOpen();
    try {
        uint64_t stored = 0, decoded = 0;
        for (int64_t at : m.key_view_entry) {
            const detail::Entry& e = m.entries[size_t(at)];
            stored = std::max(stored, alignUp(e.offset + e.stored_size) - e.offset);
            decoded = std::max(decoded, e.decoded_size);
        }
        if (!m.key_view_entry.empty())
            if (Status s = m.makeDctx(m.entries[size_t(m.key_view_entry[0])]); !s.ok()) return s;
        if (!m.whole()) m.frame_buf.reserve(size_t(stored));
        m.payload_buf.reserve(size_t(decoded));
    } catch (const std::bad_alloc&) {
        return m.err("section 'key_view'", "out of memory reserving the decode buffers");
    }
    return Status::success();
}

Status AssetReader::decodeRaySlices(uint32_t index, RaySliceView* out) const {
    try {
        return impl().decodeRaySlices(index, out);
    } catch (const std::bad_alloc&) {
        return impl().err("section 'ray_slices[" + std::to_string(index) + "]'", "out of memory");
    }
}

Status AssetReader::decodeAll(AssetData* out) const {
    const Impl& m = impl();
    if (!m.open) return m.notOpen();
    AssetData a;
    a.metadata_json.assign(m.metadata.begin(), m.metadata.end());
    a.cameras.assign(m.cameras.begin(), m.cameras.end());
    a.proxy.positions.assign(m.proxy.positions.begin(), m.proxy.positions.end());
    a.proxy.indices.assign(m.proxy.indices.begin(), m.proxy.indices.end());
    a.visibility.view_count = m.visibility.view_count;
    a.visibility.words_per_vertex = m.visibility.words_per_vertex;
    a.visibility.bits.assign(m.visibility.bits.begin(), m.visibility.bits.end());
    a.bsp.assign(m.bsp.begin(), m.bsp.end());
    a.key_views.resize(m.key_view_entry.size());
    for (uint32_t v = 0; v < a.key_views.size(); ++v) {
        if (Status s = decodeKeyView(v, &a.key_views[v]); !s.ok()) return s;
        if (Status s = m.checkSameSigning(v, a.key_views[v].signed_texels, a.key_views[0].signed_texels); !s.ok())
            return s;
    }
    a.ray_slices.resize(m.ray_slice_entry.size());
    for (uint32_t v = 0; v < a.ray_slices.size(); ++v)
        if (Status s = decodeRaySlices(v, &a.ray_slices[v]); !s.ok()) return s;
    *out = std::move(a);
    return Status::success();
}

}  // namespace ibvr::formats
