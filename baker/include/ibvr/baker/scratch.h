// ibvr/baker/scratch.h: where the baker keeps data that is too large to hold in memory.
//
// Two things in a bake grow with the volume: a compressed volume's decoded voxels (gzip NRRD,
// MetaImage .zraw, .nii.gz; an uncompressed file is memory-mapped instead, see volume.h) and the ray
// caster's bricked copy. Each is one ScratchBuffer. A buffer of at most ScratchOptions::memory_limit
// bytes is anonymous memory; a larger one is a file in ScratchOptions::directory, mapped into memory,
// so that the kernel pages it to and from disk and the process's anonymous memory stays small.
//
// Scratch files are created already unlinked (O_TMPFILE, or mkstemp and an immediate unlink): no
// name is left on disk at any point after creation, so nothing remains after an exit, a crash,
// SIGINT, SIGTERM or SIGKILL, and there is nothing to clean up. Their blocks are reserved with
// posix_fallocate before the file is mapped, so a full disk (or a file-size limit) is a Status
// naming the directory, the size and the errno text, never a SIGBUS while the buffer is written.
//
// Every file-backed buffer is announced through the reporter (setScratchReporter): the CLI prints
// one line per buffer, with its size and directory, on stderr.
#pragma once

#include <ibvr/formats/status.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace ibvr::baker {

struct ScratchOptions {
    // Where scratch files go; "" = $TMPDIR, else /tmp.
    std::string directory;
    // A buffer larger than this is file-backed. 0 = every buffer is file-backed.
    uint64_t memory_limit = uint64_t(1) << 30;
};

// Process-wide settings (the CLI sets them from --scratch-dir / --scratch-memory). Thread-safe.
void setScratchOptions(const ScratchOptions& options);
ScratchOptions scratchOptions();
// Called once per file-backed buffer with a one-line description; nullptr for none.
void setScratchReporter(std::function<void(const std::string& line)> reporter);

// A writable buffer of `size()` bytes: anonymous memory or a mapped scratch file. Move-only; the
// memory (and the file's blocks) are released by the destructor. Contents start undefined.
class ScratchBuffer {
public:
    ScratchBuffer() = default;
    ~ScratchBuffer();
    ScratchBuffer(ScratchBuffer&& o) noexcept;
    ScratchBuffer& operator=(ScratchBuffer&& o) noexcept;
    ScratchBuffer(const ScratchBuffer&) = delete;
    ScratchBuffer& operator=(const ScratchBuffer&) = delete;

    // `what` names the buffer in messages and in the report ("decoded voxels of ct.nrrd.gz").
    static formats::Status create(uint64_t bytes, const std::string& what, ScratchBuffer* out);

    uint8_t* data() const { return m_data; }
    uint64_t size() const { return m_size; }
    bool fileBacked() const { return m_file_backed; }
    // Tells the kernel the buffer is read-only from now on and is read in no particular order.
    void doneWriting() const;

private:
    uint8_t* m_data = nullptr;
    uint64_t m_size = 0;
    uint64_t m_mapped = 0;
    bool m_file_backed = false;
};

}  // namespace ibvr::baker
