// baker/src/volume/dicom_structure.cpp: the element-structure check of the DICOM reader
// (dicom_structure.h): a walk over a file's bytes, element by element, before GDCM reads them.
//
// Debian's GDCM is built with assert() on, and asserts (aborts the process) on some malformed
// element structures; it also allocates a value's declared length before reading it (a 4 GiB
// length in a 1 KiB file is a 4 GiB allocation). So the bytes are first walked element by element
// (tag, VR, length; values are not interpreted): every length must fit in what encloses it,
// sequences and items must nest and end properly, and the File Meta Information must be what the
// standard says (explicit VR little endian, group 0002, no sequences). This does not read any
// attribute; GDCM still does all of that.
#include "dicom_structure.h"

#include <cstdio>
#include <cstring>

namespace ibvr::baker::detail {

namespace {

class StructureCheck {
public:
    StructureCheck(const uint8_t* data, size_t size, const std::string& name) : m_p(data), m_size(size), m_name(name) {}

    Status run(std::string* transfer_syntax) {
        size_t pos = hasDicmPreamble(m_p, m_size) ? 132 : 0;
        // File Meta Information: explicit VR little endian, group 0002 only.
        std::string ts;
        bool have_meta = false;
        while (m_size - pos >= 4 && u16(pos, false) == 0x0002) {
            have_meta = true;
            Element e;
            if (Status s = header(pos, m_size, true, false, &e); !s.ok()) return s;
            if (e.vr == "SQ" || e.undefined)
                return errorAt(m_name, "File Meta Information", "a sequence or undefined length in group 0002");
            if (e.element == 0x0010) {
                ts.assign(reinterpret_cast<const char*>(m_p + e.value), size_t(e.length));
                while (!ts.empty() && (ts.back() == '\0' || ts.back() == ' ')) ts.pop_back();
            }
            pos = e.value + size_t(e.length);
        }
        if (m_size - pos < 8)
            return errorAt(m_name, "data set", "missing or truncated (at byte " + std::to_string(pos) + ")");
        bool explicit_vr = true, big = false;
        if (have_meta) {
            if (ts == "1.2.840.10008.1.2") explicit_vr = false;
            if (ts == "1.2.840.10008.1.2.2") big = true;
            if (ts == "1.2.840.10008.1.2.1.99")
                return errorAt(m_name, "TransferSyntaxUID",
                               "deflated data sets are not read (inflate it first, e.g. gdcmconv --raw)");
        } else {
            // No meta header: GDCM guesses explicit or implicit VR from the first element.
            explicit_vr = m_size - pos >= 6 && validVr(m_p + pos + 4);
        }
        *transfer_syntax = ts;
        m_rle = ts == "1.2.840.10008.1.2.5";
        return dataSet(pos, m_size, explicit_vr, big, false, 0, nullptr);
    }

private:
    struct Element {
        uint16_t group = 0, element = 0;
        std::string vr;
        uint64_t length = 0;
        bool undefined = false;
        size_t value = 0;  // offset of the value
    };

    uint16_t u16(size_t at, bool big) const {
        return big ? uint16_t(m_p[at] << 8 | m_p[at + 1]) : uint16_t(m_p[at] | m_p[at + 1] << 8);
    }
    uint32_t u32(size_t at, bool big) const {
        return big ? uint32_t(m_p[at]) << 24 | uint32_t(m_p[at + 1]) << 16 | uint32_t(m_p[at + 2]) << 8 | m_p[at + 3]
                   : uint32_t(m_p[at + 3]) << 24 | uint32_t(m_p[at + 2]) << 16 | uint32_t(m_p[at + 1]) << 8 | m_p[at];
    }
    // The VRs of PS3.5 6.2 (GDCM stops or asserts on any other pair of letters).
    static bool validVr(const uint8_t* v) {
        static const char* const kVrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO", "LT",
                                           "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ", "SS", "ST",
                                           "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
        for (const char* vr : kVrs)
            if (v[0] == vr[0] && v[1] == vr[1]) return true;
        return false;
    }
    static bool longVr(const std::string& vr) {
        for (const char* l : {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"})
            if (vr == l) return true;
        return false;
    }
    std::string at(size_t pos, const Element* e = nullptr) const {
        char b[64];
        if (e)
            std::snprintf(b, sizeof b, "element (%04x,%04x) at byte %zu", e->group, e->element, pos);
        else
            std::snprintf(b, sizeof b, "byte %zu", pos);
        return b;
    }

    // The element header at pos, inside [.., end); its value must fit before end.
    Status header(size_t pos, size_t end, bool explicit_vr, bool big, Element* e) const {
        if (end - pos < 8)
            return errorAt(m_name, "data set", "truncated: an element header at " + at(pos) + " is cut off");
        e->group = u16(pos, big);
        e->element = u16(pos + 2, big);
        const bool item_tag = e->group == 0xfffe;
        if (explicit_vr && !item_tag) {
            if (!validVr(m_p + pos + 4))
                return errorAt(m_name, "data set", "the VR of " + at(pos, e) + " is not a DICOM VR");
            e->vr.assign(reinterpret_cast<const char*>(m_p + pos + 4), 2);
            if (longVr(e->vr)) {
                if (end - pos < 12)
                    return errorAt(m_name, "data set", "truncated: the header of " + at(pos, e) + " is cut off");
                e->length = u32(pos + 8, big);
                e->value = pos + 12;
            } else {
                e->length = u16(pos + 6, big);
                e->value = pos + 8;
            }
        } else {
            e->length = u32(pos + 4, big);
            e->value = pos + 8;
        }
        e->undefined = e->length == 0xffffffffu;
        if (!e->undefined && e->length > end - e->value)
            return errorAt(m_name, e->group == 0x7fe0 ? "PixelData" : "data set",
                           "truncated: " + at(pos, e) + " declares " + std::to_string(e->length) + " bytes but only " +
                               std::to_string(end - e->value) + " follow");
        return Status::success();
    }

    // Elements in [pos, end) (a defined length), or up to the delimiter `until` (undefined length,
    // *stop receives the offset after it).
    Status dataSet(size_t pos, size_t end, bool explicit_vr, bool big, bool delimited, int depth, size_t* stop) {
        if (depth > kMaxDepth) return errorAt(m_name, "data set", "sequences nested more than 16 deep");
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, explicit_vr, big, &e); !s.ok()) return s;
            if (e.group == 0xfffe) {
                if (delimited && e.element == 0xe00d) {  // item delimitation
                    *stop = e.value;
                    return Status::success();
                }
                return errorAt(m_name, "data set", "an item tag where an element belongs, " + at(pos, &e));
            }
            const bool sequence = e.vr == "SQ" || (!explicit_vr && knownSequence(e)) || (e.undefined && e.vr == "UN");
            if (e.undefined) {
                if (e.group == 0x7fe0 && e.element == 0x0010 && depth == 0) {
                    if (Status s = fragments(e.value, end, big, &pos); !s.ok()) return s;
                    continue;
                }
                if (!sequence && explicit_vr)
                    return errorAt(m_name, "data set", "undefined length on " + at(pos, &e) + " (VR " + e.vr + ")");
                // An undefined-length UN is implicit VR little endian inside (PS3.5 6.2.2).
                if (Status s = items(e.value, end, e.vr == "UN" ? false : explicit_vr, e.vr == "UN" ? false : big, true,
                                     depth + 1, &pos);
                    !s.ok())
                    return s;
                continue;
            }
            if (sequence) {
                size_t ignored = 0;
                if (Status s = items(e.value, e.value + size_t(e.length), explicit_vr, big, false, depth + 1, &ignored);
                    !s.ok())
                    return s;
            }
            pos = e.value + size_t(e.length);
        }
        if (delimited) return errorAt(m_name, "data set", "truncated: an item has no end (no item delimitation)");
        return Status::success();
    }

    // The items of a sequence in [pos, end) or up to its delimiter.
    Status items(size_t pos, size_t end, bool explicit_vr, bool big, bool delimited, int depth, size_t* stop) {
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, false, big, &e); !s.ok()) return s;
            if (e.group != 0xfffe)
                return errorAt(m_name, "data set", "a sequence holds " + at(pos, &e) + ", not an item");
            if (e.element == 0xe0dd && delimited) {
                *stop = e.value;
                return Status::success();
            }
            if (e.element != 0xe000) return errorAt(m_name, "data set", "unexpected " + at(pos, &e) + " in a sequence");
            if (e.undefined) {
                if (Status s = dataSet(e.value, end, explicit_vr, big, true, depth, &pos); !s.ok()) return s;
            } else {
                if (Status s = dataSet(e.value, e.value + size_t(e.length), explicit_vr, big, false, depth, nullptr);
                    !s.ok())
                    return s;
                pos = e.value + size_t(e.length);
            }
        }
        if (delimited)
            return errorAt(m_name, "data set", "truncated: a sequence has no end (no sequence delimitation)");
        return Status::success();
    }

    // Encapsulated pixel data: items of defined length up to the sequence delimiter.
    Status fragments(size_t pos, size_t end, bool big, size_t* stop) const {
        bool first = true;  // the basic offset table
        while (pos < end) {
            Element e;
            if (Status s = header(pos, end, false, big, &e); !s.ok()) return s;
            if (e.group == 0xfffe && e.element == 0xe0dd) {
                *stop = e.value;
                return Status::success();
            }
            if (e.group != 0xfffe || e.element != 0xe000 || e.undefined)
                return errorAt(m_name, "PixelData",
                               "encapsulated pixel data holds " + at(pos, &e) + ", not a fragment");
            if (m_rle && !first)
                if (Status s = rleHeader(e.value, size_t(e.length)); !s.ok()) return s;
            first = false;
            pos = e.value + size_t(e.length);
        }
        return errorAt(m_name, "PixelData", "truncated: the encapsulated pixel data has no end");
    }

    // An RLE fragment's header (PS3.5 G.5): 1 to 15 segments, offsets from 64 on, ascending, inside the
    // fragment. GDCM's RLE decoder indexes its offset table by the segment count unchecked (a SEGV).
    Status rleHeader(size_t at_byte, size_t length) const {
        if (length < 64)
            return errorAt(m_name, "PixelData",
                           "an RLE fragment of " + std::to_string(length) + " bytes has no header");
        const uint32_t n = u32(at_byte, false);
        if (n < 1 || n > 15)
            return errorAt(m_name, "PixelData",
                           "an RLE fragment has " + std::to_string(n) + " segments (1 to 15 allowed)");
        uint32_t previous = 64;
        for (uint32_t k = 0; k < n; ++k) {
            const uint32_t off = u32(at_byte + 4 + 4 * k, false);
            if ((k == 0 && off != 64) || off < previous || off >= length)
                return errorAt(m_name, "PixelData",
                               "RLE segment " + std::to_string(k) + " offset " + std::to_string(off) +
                                   " is not in ascending order inside the " + std::to_string(length) +
                                   "-byte fragment");
            previous = off;
        }
        return Status::success();
    }

    // Sequences the reader looks into, recognised by tag where the VR is not written (implicit VR).
    static bool knownSequence(const Element& e) {
        const uint32_t t = uint32_t(e.group) << 16 | e.element;
        return t == 0x52009229 || t == 0x52009230 || t == 0x00289110 || t == 0x00209113 || t == 0x00209116 ||
               t == 0x00289145;
    }

    static constexpr int kMaxDepth = 16;
    bool m_rle = false;
    const uint8_t* m_p;
    size_t m_size;
    const std::string& m_name;
};

}  // namespace

bool hasDicmPreamble(const uint8_t* b, size_t n) { return n >= 132 && std::memcmp(b + 128, "DICM", 4) == 0; }

Status checkDicomStructure(const uint8_t* data, size_t size, const std::string& name, std::string* transfer_syntax) {
    return StructureCheck(data, size, name).run(transfer_syntax);
}

}  // namespace ibvr::baker::detail
