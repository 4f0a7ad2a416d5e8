// baker/src/volume/dicom_isolate.h: GDCM in a child process, for the DICOM reader (private to the
// baker): isolated() runs a piece of work in a forked child whose address space is capped and hands
// back what it wrote into shared memory, and RecordWriter / RecordReader carry records (the frame
// headers) through that memory. dicom_read.cpp decides what runs there; nothing here parses DICOM.
#pragma once

#include "volume_io.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>

namespace ibvr::baker::detail {

// GDCM in a child process. GDCM, as Debian builds it, asserts (aborts) or crashes on some hostile
// input (a JPEG-LS stream larger than its frame), and re-reading a data set it failed to read as
// big endian it can allocate a value's 32-bit length (4 GiB) for a file of a kilobyte (both found by
// fuzz_dicom; tests/corpus/dicom_gdcm_findings). No check of ours foresees every such path, so each
// file's headers and pixels are read by a child process that writes its result into memory shared
// with this one: a child that dies is one line naming the file and the signal, never a dead bake,
// and the child's address space is capped (not under AddressSanitizer, whose shadow memory needs
// it all) so no length field makes it allocate without bound. One fork per file read, before the
// bake's own threads start; the cost is a fraction of a millisecond.
//
// `work` writes at most `capacity` bytes at the pointer it gets and returns its Status; `take` gets
// those bytes in this process and whether work succeeded (a failing work may still leave facts
// there), unless the child died; the result is work's error, or take's.
Status isolated(const std::string& file, const char* field, size_t capacity, uint64_t memory_cap,
                const std::function<Status(uint8_t*)>& work,
                const std::function<Status(const uint8_t*, bool ok)>& take);

// The address space a child reading `bytes` of input may use: GDCM's copies of it and room for its
// codecs and tables.
uint64_t childMemoryCap(uint64_t bytes);

// Records through the shared memory of isolated(): values as their bytes, strings as a length and
// bytes. A write that does not fit, or a read past the end, makes ok() false (and does nothing), so
// a damaged or truncated record is noticed, never read beyond. dicom_read.cpp writes the not-DICOM
// flag, a count, then per frame record its fields.
class RecordWriter {
public:
    RecordWriter(uint8_t* p, size_t n) : m_p(p), m_end(p + n) {}
    template <typename T>
    void pod(const T& v) {
        bytes(&v, sizeof v);
    }
    void str(const std::string& v) {
        pod(uint32_t(v.size()));
        bytes(v.data(), v.size());
    }
    bool ok() const { return m_ok; }

private:
    void bytes(const void* d, size_t n) {
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        std::memcpy(m_p, d, n);
        m_p += n;
    }
    uint8_t* m_p;
    uint8_t* m_end;
    bool m_ok = true;
};
class RecordReader {
public:
    RecordReader(const uint8_t* p, size_t n) : m_p(p), m_end(p + n) {}
    template <typename T>
    void pod(T* v) {
        bytes(v, sizeof *v);
    }
    void str(std::string* v) {
        uint32_t n = 0;
        pod(&n);
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        v->assign(reinterpret_cast<const char*>(m_p), n);
        m_p += n;
    }
    bool ok() const { return m_ok; }

private:
    void bytes(void* d, size_t n) {
        if (!m_ok || n > size_t(m_end - m_p)) {
            m_ok = false;
            return;
        }
        std::memcpy(d, m_p, n);
        m_p += n;
    }
    const uint8_t* m_p;
    const uint8_t* m_end;
    bool m_ok = true;
};

// RecordWriter and RecordReader behind one interface, pod(v) and str(v), so that one field list (a
// template over the IO, dicom_read.cpp's frameFields) writes a record and reads it back.
struct PodWriter {  // RecordWriter's interface over const fields
    RecordWriter& w;
    template <typename T>
    void pod(const T& v) {
        w.pod(v);
    }
    void str(const std::string& v) { w.str(v); }
};
struct PodReader {
    RecordReader& r;
    template <typename T>
    void pod(T& v) {
        r.pod(&v);
    }
    void str(std::string& v) { r.str(&v); }
};

}  // namespace ibvr::baker::detail
