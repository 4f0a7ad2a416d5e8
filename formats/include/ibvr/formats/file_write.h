// ibvr/formats/file_write.h: the crash-safe whole-file write of every ibvr writer (the asset, the
// ray-slice set, PNGs, the baker's own outputs), so that every file ibvr writes is written the same
// way. Part of the writer library (ibvr_formats_writer); the runtime does not link it.
//
// The one piece of process-wide state in ibvr lives here: the halt flag that haltAtomicWrites sets
// from a tool's signal handling thread, which every later write of the process must see.
#pragma once

#include <ibvr/formats/file_read.h>
#include <ibvr/formats/status.h>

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
//
// `durable` false leaves out both fsyncs: still atomic (a reader sees the old file or the whole new
// one), but after a power loss the file may be missing or empty. For the many files of one output
// directory (slices, key views) whose completion marker (views.json) is written afterwards with
// `durable` true after syncFileSystem(dir): the marker then never outlives the files it lists.
Status writeFileAtomic(const std::string& path, const void* data, size_t size, bool durable = true);

// Flushes the file system that holds `path` (syncfs): every file written before it is on disk,
// including those written with writeFileAtomic(..., durable = false).
Status syncFileSystem(const std::string& path);

// Interruption (the tools call this on SIGINT / SIGTERM): waits until no writeFileAtomic call is
// between creating its temporary and renaming it, and from then on every writeFileAtomic call fails
// ("interrupted") before creating anything, or removes its temporary instead of renaming it. When it
// returns, this process has no temporary left on disk and renames nothing more into place.
void haltAtomicWrites();

// True when `name` (a file name or path) has the form of writeFileAtomic's temporaries,
// "<anything>.tmp-<pid>-<n>"; `pid` receives the writer's process id.
bool isAtomicWriteTemporary(const std::string& name, long* pid = nullptr);

// Removes the temporaries that writeFileAtomic calls of processes no longer running left behind
// (SIGKILL, power loss) for the output `path`: its siblings "<path>.tmp-<pid>-<n>" whose <pid> is not
// a live process. A temporary of a live process (this one, or a concurrent run) is left alone.
// Returns how many were removed; errors are ignored (the next run tries again).
size_t removeStaleTemporaries(const std::string& path);
// The same for every such temporary anywhere under the directory `dir` (recursively; symbolic links
// are not followed).
size_t removeStaleTemporariesUnder(const std::string& dir);

}  // namespace ibvr::formats
