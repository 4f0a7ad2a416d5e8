// ibvr/formats/file_io.h: whole-file I/O used by every writer and reader in ibvr (the asset, the
// ray-slice set, PNGs) and available to the baker for its own outputs, so that every file ibvr writes
// is written the same crash-safe way.
#pragma once

#include <ibvr/formats/asset.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ibvr::formats {

// Writes `size` bytes to `path` atomically: a temporary file "<path>.tmp-<pid>-<n>" in the same
// directory (so the rename stays on one file system), write, fsync, rename over `path`, fsync of the
// directory. On any failure (including a full disk or a file-size limit) the temporary is removed
// and `path` is left as it was: the previous file or none. SIGKILL between write and rename can leave
// the temporary behind, never a partial `path`. Errors name the path and the system's reason.
// Thread-safe (distinct temporaries per call).
Status writeFileAtomic(const std::string& path, const void* data, size_t size);

// Reads the whole file at `path`, refusing (before allocating) a file larger than `max_bytes`.
Status readFileCapped(const std::string& path, uint64_t max_bytes, std::vector<uint8_t>* out);

} // namespace ibvr::formats
