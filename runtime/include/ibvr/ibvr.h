/* ibvr/ibvr.h: the ibvr runtime, a C API that renders opacity light field assets (.olf) inside a
 * host application's OpenGL ES 3.0 (or desktop OpenGL 3.3 core) context.
 *
 * Two objects:
 *   ibvr_asset     an opened .olf file: parsed and validated, no GL needed. Key views (one zstd frame
 *                  each) are decoded on demand by the renderers that use the asset.
 *   ibvr_renderer  GL resources for drawing one asset in one GL context (or share group): a texture
 *                  array of key-view slots, a program, buffers. Draws with unstructured lumigraph
 *                  blending (Buehler et al. 2001) of the key views over the proxy mesh, triangles
 *                  back to front from the asset's BSP tree, composited premultiplied over whatever the
 *                  host has drawn.
 *
 * Conventions
 *   - Every function returns an ibvr_result (or a plain value that cannot fail). Created objects come
 *     back through out-parameters, which are set to NULL on failure. *_destroy(NULL) is a no-op.
 *   - Create-info structs mean their defaults when zero-initialised ({0} in C, {} in C++); a NULL
 *     create-info pointer is the same as a zeroed one.
 *   - Structs that cross the API (create-infos, ibvr_asset_info, ibvr_frame_stats) start with
 *     `uint32_t struct_size`, so that later versions can append fields without breaking hosts built
 *     against this header: set it to sizeof(the struct), or leave it 0, which means the 0.1 layout
 *     (the one in this header). The library reads, or fills, only the layout the size names; a size
 *     it does not know (a header newer than the library, or a corrupt value) is
 *     IBVR_ERROR_INVALID_ARGUMENT. Fields are only ever appended.
 *   - Failures that carry details fill an optional caller-owned ibvr_error (pass NULL if you do not
 *     want it) and are also sent to the log callback. Messages name the file, the section or field
 *     and the problem, e.g. "head.olf: key view 12: checksum mismatch".
 *   - No global state: everything lives in the objects. No exceptions cross this API.
 *   - Matrices are column-major float[16] (OpenGL convention: element (row r, column c) at [c*4 + r]),
 *     mapping world space to eye space (view) and eye space to clip space (projection).
 *   - Images follow the asset's camera convention (formats/SPEC.md §6.2, docs/cli.md "Camera"): pixel
 *     (i, j), j counted from the TOP row, looks through its centre. ibvr_camera_matrices() builds the
 *     matrices for which GL's rasterisation reproduces exactly that convention once the framebuffer is
 *     read back with its bottom row last.
 *
 * Thread safety
 *   - ibvr_asset functions are thread-safe (an asset is immutable after opening; key-view decoding is
 *     serialised by a mutex inside the asset), so several renderers may share one asset.
 *   - An ibvr_renderer belongs to the GL context that was current at its creation (or its share
 *     group) and must be used from one thread at a time, with that context current. A draw that
 *     loads many views may decode them on a helper thread that it joins before returning (see
 *     IBVR_RENDERER_NO_THREADS); callbacks are always called on the caller's thread.
 *
 * Memory
 *   - Everything the library allocates comes from the allocator given at creation (ibvr_allocator;
 *     default malloc/free): the objects, the asset's bytes, the parsed sections, zstd's decompression
 *     context, decoded key views, per-frame buffers (vertex data, view selections, upload staging)
 *     and the asset's name. A renderer uses its own create-info's allocator for what it owns and the
 *     asset's for decoding key views. On success paths nothing else is allocated (tested by counting
 *     operator new during open and streaming draws).
 *   - Exceptions: the text of a failure or log message is built with std::string (heap) on the way
 *     out; the GL driver allocates as it sees fit.
 *   - Memory use: an open asset holds its header, section table and small sections decoded
 *     (cameras, proxy, visibility bits, BSP), plus a copy of all its bytes when opened from memory
 *     or, opened from a file, one buffer of the largest key-view frame read so far; a renderer
 *     holds one staging buffer of a key-view slot and its per-frame arrays, proportional to the
 *     proxy's triangle count.
 *
 * Caps on untrusted input (ibvr_asset_open_info; zero selects the default)
 *   file size 16 GiB, 65536 views, 8192 x 8192 pixels per key view (2^26), 2^26 proxy triangles,
 *   and, not adjustable here, 2^26 vertices, 2^27 BSP nodes, 8 GiB decoded per section. An asset
 *   over a cap fails to open with IBVR_ERROR_INVALID_ASSET naming the field and the cap.
 */
#ifndef IBVR_IBVR_H
#define IBVR_IBVR_H

#include <stddef.h>
#include <stdint.h>

/* Symbol visibility: the shared library (CMake -DIBVR_SHARED=ON) exports these functions and
 * nothing else; the static library needs no attribute. */
#if defined(IBVR_SHARED_BUILD) && (defined(__GNUC__) || defined(__clang__))
#define IBVR_API __attribute__((visibility("default")))
#else
#define IBVR_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---- Version ------------------------------------------------------------------------------------ */

#define IBVR_VERSION_MAJOR 0
#define IBVR_VERSION_MINOR 1
#define IBVR_VERSION_PATCH 0
#define IBVR_MAKE_VERSION(major, minor, patch) \
    ((((uint32_t)(major)) << 22) | (((uint32_t)(minor)) << 12) | ((uint32_t)(patch)))
/* The version this header describes. Compare with ibvr_version() at run time: a library with the
 * same major and an equal or newer minor version is compatible. */
#define IBVR_VERSION IBVR_MAKE_VERSION(IBVR_VERSION_MAJOR, IBVR_VERSION_MINOR, IBVR_VERSION_PATCH)
#define IBVR_VERSION_GET_MAJOR(v) (((uint32_t)(v)) >> 22)
#define IBVR_VERSION_GET_MINOR(v) ((((uint32_t)(v)) >> 12) & 0x3ffu)
#define IBVR_VERSION_GET_PATCH(v) (((uint32_t)(v)) & 0xfffu)

/* The version of the library actually linked (IBVR_MAKE_VERSION encoding). */
IBVR_API uint32_t ibvr_version(void);
/* "MAJOR.MINOR.PATCH"; static storage. */
IBVR_API const char* ibvr_version_string(void);

/* ---- Results, errors, logging ------------------------------------------------------------------- */

typedef enum ibvr_result {
    IBVR_SUCCESS = 0,
    IBVR_ERROR_INVALID_ARGUMENT = 1, /* NULL where an object is required, out-of-range value */
    IBVR_ERROR_OUT_OF_MEMORY = 2,    /* the allocator (or operator new) failed */
    IBVR_ERROR_IO = 3,               /* the file could not be opened or read */
    IBVR_ERROR_INVALID_ASSET = 4,    /* corrupt, truncated, hostile or unsupported asset bytes */
    IBVR_ERROR_GL = 5,               /* missing GL function, unsupported context, shader or GL error */
    IBVR_ERROR_LIMIT = 6,            /* the asset exceeds a cap of the runtime or of the GL context */
    IBVR_ERROR_NOT_LOADED = 7        /* a streaming source has not loaded the bytes yet (ibvr_asset_source) */
} ibvr_result;

/* A short English description of `result` ("success", "invalid asset", ...); static storage. */
IBVR_API const char* ibvr_result_string(ibvr_result result);

/* Caller-owned buffer for the message of a failure. Always NUL-terminated; truncated if longer. */
typedef struct ibvr_error {
    char message[1024];
} ibvr_error;

typedef enum ibvr_log_level {
    IBVR_LOG_DEBUG = 0,
    IBVR_LOG_INFO = 1,
    IBVR_LOG_WARNING = 2, /* e.g. a key view failed its checksum while streaming and was left out */
    IBVR_LOG_ERROR = 3    /* an API call is about to fail; the same text goes into ibvr_error */
} ibvr_log_level;

/* Called synchronously from the thread that called into the runtime; `message` is valid only for
 * the duration of the call. Must not call back into the object that logs. */
typedef void (*ibvr_log_fn)(void* user, ibvr_log_level level, const char* message);

typedef struct ibvr_log_callback {
    ibvr_log_fn fn; /* NULL: no logging */
    void* user;
    ibvr_log_level min_level; /* messages below this level are not sent (zero: everything) */
} ibvr_log_callback;

/* Both NULL: malloc/free. Either NULL while the other is set is IBVR_ERROR_INVALID_ARGUMENT.
 * alloc must return memory aligned to `alignment` (a power of two, at most 64) or NULL. */
typedef struct ibvr_allocator {
    void* (*alloc)(void* user, size_t size, size_t alignment);
    void (*free)(void* user, void* ptr); /* ptr is never NULL */
    void* user;
} ibvr_allocator;

/* ---- Cameras ------------------------------------------------------------------------------------ */

/* The asset's camera record (formats/camera.h): N = normalize(at - eye), U = normalize(N x up),
 * V = U x N; fov_deg is the FULL vertical angle; ortho_height > 0 selects an orthographic camera
 * whose view window is ortho_height world units high; width x height pixels. */
typedef struct ibvr_camera {
    double eye[3];
    double at[3];
    double up[3];
    double fov_deg;
    double ortho_height;
    uint32_t width;
    uint32_t height;
} ibvr_camera;

/* Builds the view and projection matrices of `camera` with clip planes at depths near_z and far_z
 * (along N, world units; 0 < near_z < far_z for perspective, near_z < far_z for orthographic).
 * Rendering with these matrices into a width x height viewport reproduces the camera convention:
 * the fragment of GL pixel (i, height-1-j) is the ray of contract pixel (i, j). Pure math, no GL.
 * Fails with IBVR_ERROR_INVALID_ARGUMENT for degenerate cameras (eye == at, up parallel to N, zero
 * size, fov outside (0, 180)). */
IBVR_API ibvr_result ibvr_camera_matrices(const ibvr_camera* camera, double near_z, double far_z, float view[16],
                                          float projection[16]);

/* ---- Assets ------------------------------------------------------------------------------------- */

typedef struct ibvr_asset ibvr_asset;

typedef struct ibvr_asset_open_info {
    uint32_t struct_size; /* sizeof(ibvr_asset_open_info) or 0 (see Conventions) */
    ibvr_allocator allocator;
    ibvr_log_callback log;
    /* Caps checked before any allocation; zero means the default (see "Caps" above). */
    uint64_t max_file_bytes;
    uint32_t max_views;
    uint32_t max_view_pixels;
    uint32_t max_triangles;
} ibvr_asset_open_info;

/* Opens and validates an asset file: header, section table, metadata, cameras, proxy, visibility
 * and BSP are parsed and checked; key views are bounds-checked and later decoded on demand, each
 * from its own zstd frame with its checksum. Safe for untrusted input. Needs no GL context.
 * Failure modes: IBVR_ERROR_IO (cannot open/read), IBVR_ERROR_INVALID_ASSET (corrupt or unsupported;
 * the message names file, section, field; also an asset over a cap), IBVR_ERROR_OUT_OF_MEMORY,
 * IBVR_ERROR_INVALID_ARGUMENT (NULL path or out_asset, half-set allocator, unknown struct_size).
 * The asset keeps the file open (one descriptor, close-on-exec, until ibvr_asset_destroy) and reads
 * only the header, the table and the small sections here; each key view's frame is read when a
 * renderer first needs it, so opening costs what it reads, not the file's size. Renaming or
 * deleting the file afterwards is harmless (ibvr-bake replaces assets by rename); changing it in
 * place makes the changed key views fail their checksums when read (logged, left out of frames,
 * never drawn unverified). ibvr_asset_open_memory reads everything at once instead. `path` and
 * `info` need to live only during the call. */
IBVR_API ibvr_result ibvr_asset_open_file(const char* path, const ibvr_asset_open_info* info, ibvr_asset** out_asset,
                                          ibvr_error* out_error);

/* As ibvr_asset_open_file, from memory. The bytes are copied; `data` may be freed afterwards.
 * `name` (may be NULL: "<memory>") is used in messages only. Failure modes as for open_file, without
 * IBVR_ERROR_IO; data == NULL with size > 0 is IBVR_ERROR_INVALID_ARGUMENT. */
IBVR_API ibvr_result ibvr_asset_open_memory(const void* data, size_t size, const char* name,
                                            const ibvr_asset_open_info* info, ibvr_asset** out_asset,
                                            ibvr_error* out_error);

/* A source of the asset's bytes that the host reads for the runtime: an asset streamed over HTTP
 * range requests (the web viewer), a cache, a custom container. `read` copies `size` bytes at
 * `offset` into `dst` and returns IBVR_READ_OK, IBVR_READ_PENDING when the host has not loaded those
 * bytes yet, or IBVR_READ_ERROR. It is called during ibvr_asset_* and ibvr_renderer_draw calls, on
 * the calling thread (never on the renderer's helper thread: see IBVR_RENDERER_NO_THREADS), and must
 * not call back into ibvr. */
typedef enum ibvr_read_result { IBVR_READ_OK = 0, IBVR_READ_PENDING = 1, IBVR_READ_ERROR = 2 } ibvr_read_result;
typedef struct ibvr_asset_source {
    uint32_t struct_size; /* sizeof(ibvr_asset_source) or 0 */
    ibvr_read_result (*read)(void* user, uint64_t offset, size_t size, void* dst);
    void* user;
    uint64_t size; /* the asset's size in bytes */
} ibvr_asset_source;

/* As ibvr_asset_open_file, reading through `source`: the header, the table, the small sections and
 * the start of key view 0 here (ibvr_asset_open_prefix says which bytes), each key view's frame when
 * a draw needs it. A key view whose bytes are pending is not an error: the draw that wants it uses
 * the nearest resident view instead (ibvr_frame_stats.views_pending counts them) and a later draw,
 * once the host has the bytes, loads it. Checksums are checked as for a file. Failure modes as for
 * open_file, and IBVR_ERROR_NOT_LOADED when bytes the open reads are pending (the message names
 * them). `source` is copied; its `user` must outlive the asset. */
IBVR_API ibvr_result ibvr_asset_open_source(const ibvr_asset_source* source, const char* name,
                                            const ibvr_asset_open_info* info, ibvr_asset** out_asset,
                                            ibvr_error* out_error);

/* For a streaming host before ibvr_asset_open_source: given the asset's first `size` bytes, the
 * bytes [0, *out_needed) the open reads (with fewer than 64 bytes: 64; with the header: through the
 * section table; with the table: through the small sections and the first 256 bytes of key view 0).
 * Fetch that many and call again until *out_needed <= size. IBVR_ERROR_INVALID_ASSET (with the
 * field, as an open names it) for bytes that are not an asset; IBVR_ERROR_INVALID_ARGUMENT for NULL
 * out_needed, or NULL data with size > 0. */
IBVR_API ibvr_result ibvr_asset_open_prefix(const void* data, size_t size, uint64_t* out_needed, ibvr_error* out_error);

/* Where key view `index`'s frame lies in the asset's bytes: [*out_offset, *out_offset + *out_size),
 * the padding after it included (what decoding it reads): what a streaming host fetches for it.
 * Failure modes: IBVR_ERROR_INVALID_ARGUMENT for NULL arguments or index >= view_count. */
IBVR_API ibvr_result ibvr_asset_key_view_range(const ibvr_asset* asset, uint32_t index, uint64_t* out_offset,
                                               uint64_t* out_size);

/* Destroys the asset. Every renderer created from it must be destroyed first. NULL is a no-op. */
IBVR_API void ibvr_asset_destroy(ibvr_asset* asset);

typedef struct ibvr_asset_info {
    uint32_t struct_size; /* set by the caller: sizeof(ibvr_asset_info) or 0 (see Conventions) */
    uint32_t format_major, format_minor;
    uint64_t file_bytes;
    uint32_t view_count;
    uint32_t vertex_count;
    uint32_t triangle_count;
    uint32_t bsp_node_count;
    float bounds_min[3], bounds_max[3];       /* axis-aligned box of the proxy mesh (world units) */
    uint32_t max_view_width, max_view_height; /* largest camera image size */
    /* Bytes of GPU memory of one key-view slot that holds the asset's largest view whole, and of a
     * slot per view: upper bounds, and the units of ibvr_renderer_create_info.texture_memory_cap.
     * A renderer's slots fit the crops of the views it holds (a key view is transparent outside
     * its crop), usually much less: ibvr_frame_stats.texture_bytes says what it uses. */
    uint64_t key_view_slot_bytes;
    uint64_t key_view_texture_bytes;
} ibvr_asset_info;

/* Fills *out_info (the layout its struct_size names). Failure modes: IBVR_ERROR_INVALID_ARGUMENT for
 * a NULL argument or an unknown struct_size; *out_info is then left unchanged. Cannot fail otherwise. */
IBVR_API ibvr_result ibvr_asset_get_info(const ibvr_asset* asset, ibvr_asset_info* out_info);

/* The key view camera `index`. Failure modes: IBVR_ERROR_INVALID_ARGUMENT for a NULL argument or
 * index >= view_count; *out_camera is then left unchanged. */
IBVR_API ibvr_result ibvr_asset_get_camera(const ibvr_asset* asset, uint32_t index, ibvr_camera* out_camera);

/* The proxy mesh the light field is drawn on, for hosts that draw it themselves (a wireframe,
 * picking, their own depth pre-pass): world-space positions, xyz float triplets, and triangles,
 * three uint32 vertex indices each, counter-clockwise seen from outside. The arrays are owned by the
 * asset and valid until ibvr_asset_destroy. */
typedef struct ibvr_proxy_mesh {
    const float* positions;  /* 3 * vertex_count floats */
    const uint32_t* indices; /* 3 * triangle_count indices, each < vertex_count */
    uint32_t vertex_count;
    uint32_t triangle_count;
} ibvr_proxy_mesh;

/* Failure modes: IBVR_ERROR_INVALID_ARGUMENT for a NULL argument. An asset with an empty proxy
 * gives counts of 0 and NULL arrays. */
IBVR_API ibvr_result ibvr_asset_get_proxy(const ibvr_asset* asset, ibvr_proxy_mesh* out_mesh);

/* The asset's metadata JSON (source volume, transfer function, bake parameters), NUL-terminated,
 * owned by the asset and valid until ibvr_asset_destroy. Cannot fail: a NULL asset gives "". The
 * runtime checks only that it holds no NUL byte, not that it is UTF-8 or parses: treat it as
 * untrusted JSON (formats/SPEC.md §6.1 lists the keys bakers write). */
IBVR_API const char* ibvr_asset_metadata_json(const ibvr_asset* asset);

/* Near and far depths (along the camera's N) that enclose the proxy mesh, with a small margin, for
 * ibvr_camera_matrices. near is clamped to at least far * 1e-4 for perspective cameras; when the
 * proxy lies wholly behind a perspective camera the range is (1e-4, 1), which draws nothing.
 * Failure modes: IBVR_ERROR_INVALID_ARGUMENT for a NULL argument or a camera with eye == at or a
 * non-finite position; the outputs are then left unchanged. */
IBVR_API ibvr_result ibvr_asset_depth_range(const ibvr_asset* asset, const ibvr_camera* camera, double* out_near,
                                            double* out_far);

/* ---- Renderers ---------------------------------------------------------------------------------- */

typedef struct ibvr_renderer ibvr_renderer;

typedef void (*ibvr_gl_proc)(void);
/* Resolves an OpenGL (ES) function by name, e.g. eglGetProcAddress or glfwGetProcAddress. */
typedef ibvr_gl_proc (*ibvr_get_proc_address_fn)(const char* name);

typedef struct ibvr_renderer_create_info {
    uint32_t struct_size; /* sizeof(ibvr_renderer_create_info) or 0 (see Conventions) */
    ibvr_allocator allocator;
    ibvr_log_callback log;
    /* Every GL function the runtime calls is loaded through this. NULL: the library uses the
     * OpenGL ES 3 symbols it was linked against (libGLESv2). */
    ibvr_get_proc_address_fn get_proc_address;
    /* GPU memory for key views, in bytes, counted in whole-view slots (cap /
     * ibvr_asset_info.key_view_slot_bytes slots at most; fitted slots take less). 0: enough for
     * every view of the asset (subject to GL_MAX_ARRAY_TEXTURE_LAYERS). Below the asset's size only
     * the views in use stay resident (least recently used slots are reused) and the others stream in
     * from their zstd frames. At least one slot. */
    uint64_t texture_memory_cap;
    /* Key views that may be decoded and uploaded per draw for views the frame needs. 0: unlimited:
     * every needed view is made resident before drawing, so every frame is exact, at the price of a
     * stall when the eye jumps far. N > 0: at most N; until the others arrive (next frames) a vertex
     * whose view is not resident uses the resident view closest in direction instead. */
    uint32_t max_uploads_per_draw;
    /* Views predicted next (closest to the eye after those in use) decoded per draw into free or
     * least recently used slots. 0: default (2); negative: no prefetching. */
    int32_t prefetch_per_draw;
    /* Views blended per vertex, k in [1, 4]. 0: 4, the four key views around an eye between them,
     * blended evenly. Anything above 4 is IBVR_ERROR_INVALID_ARGUMENT. 3 costs about 20 % less
     * time per frame and blurs less between views, at lower quality (docs/benchmarks.md, "Four
     * views per vertex as the default"; until 2026-12-24, 0 meant 3). */
    uint32_t views_per_vertex;
    /* ULR resolution penalty weight, relative to the angle penalty in radians. 0: 0.3
     * (docs/benchmarks.md, "Blending weights"); negative: 0. */
    float resolution_weight;
    /* Appended after the 0.1 layout (IBVR_RENDERER_CREATE_INFO_SIZE_0_1 bytes, which struct_size 0
     * also means): set struct_size to sizeof(ibvr_renderer_create_info) to pass it. */
    uint32_t flags; /* IBVR_RENDERER_* below; 0: the defaults */
} ibvr_renderer_create_info;
#define IBVR_RENDERER_CREATE_INFO_SIZE_0_1 offsetof(ibvr_renderer_create_info, flags)

/* Renderer flags (ibvr_renderer_create_info.flags).
 * Key-view slots are allocated as draws need them by default: the texture arrays start with one
 * slot and grow (by half their size at least, the slots already filled copied on the GPU) when a
 * frame needs more views than they hold, up to what texture_memory_cap allows. Each slot fits the
 * largest crop of the views loaded so far (read from the first bytes of each view's frame before
 * it is loaded), plus a border, rounded up to 8 texels; a view with a larger crop resizes the
 * slots (the resident views are then decoded again). GPU memory then follows the views the frames
 * have used and the part of the image they cover, not the asset's size, and creating a renderer
 * costs little. Because the default draw never calls glGetError, a growth that runs out of GPU
 * memory shows only with IBVR_DRAW_CHECK_GL_ERRORS (or the host's own glGetError). */
#define IBVR_RENDERER_ALLOCATE_ALL_SLOTS                                                             \
    0x1u /* allocate every slot (what texture_memory_cap allows) at create, each fitting the largest \
            crop of the asset (every view's crop read at create): no texture allocation during       \
            draws, GL_OUT_OF_MEMORY reported by create */
/* By default a draw that loads 8 views or more while the slot arrays grow (the first frame, a
 * turn to an unseen side) decodes them on a helper thread while the calling thread creates the
 * larger arrays and uploads: the thread is started by that draw and joined before it returns,
 * takes the asset's decode mutex, never calls the host's allocator or log callback, and changes
 * nothing of what is drawn (the same views, bytes, failures and statistics; docs/embedding.md,
 * "GPU memory and streaming"). Its transient buffer is the prepared slots (at most 128 MiB, from the allocator).
 * This flag keeps all the work on the calling thread; builds without threads (a browser build
 * without pthreads), a calling thread that may run on one CPU only (its affinity), an asset read
 * through a host's source (ibvr_asset_open_source: its callback is called on the calling thread)
 * and a failed pthread_create do the same without it. */
#define IBVR_RENDERER_NO_THREADS 0x2u
#define IBVR_RENDERER_KNOWN_FLAGS 0x3u /* every flag above; any other bit is IBVR_ERROR_INVALID_ARGUMENT */

/* Creates GL resources for drawing `asset`. Preconditions: a GL ES 3.0+ (or desktop GL 3.3 core+)
 * context is current on the calling thread; `asset` outlives the renderer. The GL bindings this
 * call changes (texture, buffer, vertex array, unpack state) are restored before it returns.
 * Key views are not decoded here; the first draw decodes the ones it needs. Cost: compiling the
 * programs and a one-slot texture array (16-20 ms on llvmpipe, docs/benchmarks.md "Start-up"),
 * or with IBVR_RENDERER_ALLOCATE_ALL_SLOTS the whole array as well.
 * Failure modes: IBVR_ERROR_GL (missing function, shader compile/link log in the message, texture
 * allocation failed, a GL error already pending when it was called: see "GL errors" at
 * ibvr_renderer_draw), IBVR_ERROR_LIMIT (slot size above GL_MAX_TEXTURE_SIZE),
 * IBVR_ERROR_OUT_OF_MEMORY, IBVR_ERROR_INVALID_ARGUMENT (NULL asset or out_renderer, half-set
 * allocator, unknown struct_size, views_per_vertex above 4, unknown flags). */
IBVR_API ibvr_result ibvr_renderer_create(ibvr_asset* asset, const ibvr_renderer_create_info* info,
                                          ibvr_renderer** out_renderer, ibvr_error* out_error);

/* Deletes the renderer's GL objects. Precondition: its GL context (or one of its share group) is
 * current. NULL is a no-op. */
IBVR_API void ibvr_renderer_destroy(ibvr_renderer* renderer);

/* Draw flags. */
#define IBVR_DRAW_NO_DEPTH_TEST 0x1u /* do not test against the host's depth buffer */
#define IBVR_DRAW_DEPTH_WRITE                                           \
    0x2u /* write the proxy's depth (off by default: the light field is \
            translucent) */
#define IBVR_DRAW_ALL_LAYERS                                               \
    0x4u /* composite every front-facing proxy layer back to front, as the \
            seed paper did, instead of the nearest one (see below) */
#define IBVR_DRAW_NO_DEPTH_CORRECTION                         \
    0x8u /* sample every key view where the eye ray meets the \
       proxy, ignoring the asset's depth planes (see below) */
#define IBVR_DRAW_CHECK_GL_ERRORS                                        \
    0x10u /* check glGetError before and after the draw (see "GL errors" \
             below); off by default: a draw then never calls glGetError */
#define IBVR_DRAW_CUBIC                                                                           \
    0x20u /* Catmull-Rom bicubic lookups of the key views instead of bilinear ones: sharper where \
             a pixel falls between key-view texels, five bilinear taps per view (see below) */
#define IBVR_DRAW_NO_MINIFY                                                                      \
    0x40u /* where the key views are minified (see "Filtering" below), one bilinear tap per view \
             as elsewhere instead of four over the pixel's footprint */
#define IBVR_DRAW_KNOWN_FLAGS 0x7fu /* every flag above; any other bit is IBVR_ERROR_INVALID_ARGUMENT */

typedef struct ibvr_view {
    float view[16];       /* world -> eye, column-major */
    float projection[16]; /* eye -> clip, column-major; perspective or orthographic */
    /* x, y, width, height in pixels. width and height 0: the host's current GL_VIEWPORT. A negative
     * width or height, or only one of them 0, is IBVR_ERROR_INVALID_ARGUMENT; a width or height
     * beyond GL_MAX_VIEWPORT_DIMS (or, without IBVR_DRAW_ALL_LAYERS, GL_MAX_TEXTURE_SIZE: the
     * nearest-layer target) is IBVR_ERROR_LIMIT. */
    int32_t viewport[4];
    uint32_t flags; /* IBVR_DRAW_* */
} ibvr_view;

/* Draws the light field into the currently bound draw framebuffer.
 *
 * Layers. A key-view pixel holds the whole ray integral behind the FIRST proxy surface that pixel's
 * ray meets, so where the eye's ray crosses the proxy more than once (a concave proxy: a jaw, a
 * spine, a clip cap seen past the outer wall) only the nearest front-facing layer may contribute;
 * drawing the deeper layers too counts their volume twice. By default the draw therefore renders
 * the nearest layer into a renderer-owned offscreen colour + depth target of the viewport's size
 * (front to back, depth-tested, BSP order reversed) and then composites that target over the host's
 * framebuffer in one full-viewport pass that carries the proxy's depth (gl_FragDepth), so host
 * geometry in front still hides it. IBVR_DRAW_ALL_LAYERS instead blends every front-facing
 * triangle straight into the host's framebuffer in BSP back-to-front order (the seed paper's
 * method; no offscreen target; measurably worse on concave proxies, see README).
 *
 * Depth correction. A key-view pixel's content usually lies behind the proxy surface (see-through
 * volumes: ribs at many depths behind a chest's skin), so sampling each key view where the eye's ray
 * meets the proxy ghosts such content at views between the key views. When the asset's key views
 * carry depth planes (formats/SPEC.md §6.6; ibvr_asset_info.key_view_slot_bytes then includes an
 * R8 depth slot), each fragment instead walks its eye ray, per key view, to where that view's
 * depth plane places the content (up to four search steps, never in front of the proxy) and samples
 * there; the ULR weights stay those of the proxy. Views without a depth plane, and every view with
 * IBVR_DRAW_NO_DEPTH_CORRECTION, are sampled at the proxy; an asset without depth planes draws
 * exactly as with the flag. Whether the asset has depth planes is read at open from its first key
 * view that shows something (bakers write them for every view or none); a later view with a
 * depth plane in an asset whose first such view has none is drawn uncorrected (logged once).
 *
 * Filtering. Key views are looked up bilinearly by default. IBVR_DRAW_CUBIC looks them up with a
 * Catmull-Rom bicubic (five bilinear taps per view), clamped to a valid premultiplied colour
 * (0 <= rgb <= alpha <= 1); its programs are compiled by the first draw that asks for them, about
 * as long as ibvr_renderer_create takes to compile its own. It keeps detail that a bilinear lookup
 * between texels blurs, at a higher fragment cost: docs/benchmarks.md, "Image quality past the
 * bilinear limit", has what it gains and costs. Assets baked with `ibvr-bake bake --supersample 2`
 * gain most from it.
 * Where the key views are minified, a pixel covering more than 1.25 key texels across at the
 * asset's centre (the camera farther away than the key cameras, a viewport smaller than the key
 * views, or key views baked finer than the viewport), each view is looked up as the mean of four
 * bilinear taps spread over the pixel's footprint (a box of up to 4 x 4 texels), instead of one
 * tap that aliases; IBVR_DRAW_CUBIC then does not apply. Its programs, too, are compiled by the
 * first draw that needs them. IBVR_DRAW_NO_MINIFY keeps one bilinear tap (docs/benchmarks.md,
 * "Minified key views").
 *
 * Composites premultiplied "over" what the host has drawn (glBlendFuncSeparate(ONE,
 * ONE_MINUS_SRC_ALPHA, ONE, ONE_MINUS_SRC_ALPHA)), tests against the host's depth buffer with
 * GL_LEQUAL and writes no depth unless asked (flags). The host's scissor, stencil, colour mask and
 * framebuffer are honoured, never changed.
 *
 * GL state set during the call and restored before it returns (as Dear ImGui's OpenGL3 backend
 * does): current program, vertex array binding, GL_ARRAY_BUFFER binding, active texture unit,
 * GL_TEXTURE_2D_ARRAY, GL_TEXTURE_2D and sampler bindings of units 0, 1 and 2, the draw and read
 * framebuffer bindings, colour and depth clear values, GL_SCISSOR_TEST and GL_STENCIL_TEST enables
 * and the colour write mask (changed only while drawing into the offscreen target), GL_BLEND enable, blend functions
 * and equations, GL_DEPTH_TEST enable, depth function, depth write mask, GL_CULL_FACE enable (back faces are culled on
 * the CPU), GL_SAMPLE_ALPHA_TO_COVERAGE enable, viewport, GL_PIXEL_UNPACK_BUFFER binding and the GL_UNPACK_*
 * pixel-store parameters (key views streamed in during the draw).
 *
 * Key views the frame needs and that are not resident are decoded and uploaded here (see
 * max_uploads_per_draw). A key view that fails its checksum or decoding is reported through the log
 * callback (IBVR_LOG_WARNING), left out from then on, and the frame is still drawn from the others.
 * GL errors. GL keeps one error flag per kind until glGetError reads it, so a library that calls
 * glGetError takes whatever the host left pending and cannot tell it from its own. By default a
 * draw therefore never calls glGetError: the host's pending errors stay where they are for the
 * host to read, and GL failures show as IBVR_ERROR_GL only where ibvr can see them without the
 * error flags (an incomplete offscreen target). With IBVR_DRAW_CHECK_GL_ERRORS the draw first reads
 * the pending errors: if there are any, it draws nothing and returns IBVR_ERROR_GL with a message
 * that names them as pending before the call (the host's, reported, not lost); otherwise it draws
 * and then reads them again, and any error now is ibvr's (IBVR_ERROR_GL, the state restored).
 * ibvr_renderer_create checks always: it must know whether its textures were allocated. A GL error
 * pending when it is called makes it fail with IBVR_ERROR_GL naming that error as the host's,
 * before it creates anything.
 *
 * Returns IBVR_ERROR_INVALID_ARGUMENT for NULL arguments, a singular view matrix, unknown flags or
 * a negative (or half-zero) viewport size; IBVR_ERROR_LIMIT for a viewport larger than GL allows
 * (see ibvr_view); IBVR_ERROR_GL as said above. */
IBVR_API ibvr_result ibvr_renderer_draw(ibvr_renderer* renderer, const ibvr_view* view);

typedef struct ibvr_frame_stats {
    uint32_t struct_size;     /* set by the caller: sizeof(ibvr_frame_stats) or 0 (see Conventions) */
    uint32_t triangles_drawn; /* front-facing triangles with at least one key view */
    uint32_t views_used;      /* distinct key views blended by the last draw */
    uint32_t uploads;         /* key views decoded and uploaded during the last draw (incl. prefetch) */
    uint32_t fallbacks;       /* needed views replaced by a resident one (budget or slots exhausted) */
    uint32_t slot_count;      /* key-view slots allocated so far (texture array layers; they grow
                                 as frames need them unless IBVR_RENDERER_ALLOCATE_ALL_SLOTS) */
    uint32_t resident_views;  /* views resident after the last draw */
    uint32_t failed_views;    /* views left out since creation (checksum or decode failure) */
    uint64_t texture_bytes;   /* GPU memory of the key-view slots allocated so far */
    /* Appended after the 0.1 layout (IBVR_FRAME_STATS_SIZE_0_1 bytes, which struct_size 0 also
     * means: a caller that passes it gets the fields above only). Set struct_size to
     * sizeof(ibvr_frame_stats) to get these. */
    uint32_t views_wanted;   /* distinct key views the last draw's vertices selected */
    uint32_t views_missing;  /* of those, not resident in time: drawn from a substitute or left out */
    uint32_t prefetched;     /* of `uploads`, views decoded ahead of need (predicted next views) */
    uint32_t frame_complete; /* 1: the last draw used every view it wanted (views_missing 0), so its
                                image is the one an unlimited upload budget gives; 0 otherwise */
    uint32_t decoded_ahead;  /* of `uploads`, views decoded on the helper thread while the slot
                                arrays grew (0 with IBVR_RENDERER_NO_THREADS) */
    uint32_t views_pending;  /* of views_missing, those whose bytes a streaming source has not
                                loaded yet (ibvr_asset_open_source) */
} ibvr_frame_stats;
#define IBVR_FRAME_STATS_SIZE_0_1 40u /* the first layout: struct_size .. texture_bytes */

/* Statistics of the last draw (all zero before the first). Failure modes: IBVR_ERROR_INVALID_ARGUMENT
 * for a NULL argument or an unknown struct_size; *out_stats is then left unchanged. */
IBVR_API ibvr_result ibvr_renderer_get_stats(const ibvr_renderer* renderer, ibvr_frame_stats* out_stats);

/* The key views blended by the last draw (those counted in ibvr_frame_stats.views_used), in
 * increasing index order: writes min(capacity, count) indices to out_views (may be NULL when
 * capacity is 0) and the full count to *out_count. For viewers that highlight the cameras in use.
 * Failure modes: IBVR_ERROR_INVALID_ARGUMENT for a NULL renderer or out_count, or for out_views NULL
 * with capacity > 0. */
IBVR_API ibvr_result ibvr_renderer_get_used_views(const ibvr_renderer* renderer, uint32_t* out_views, uint32_t capacity,
                                                  uint32_t* out_count);

/* The key views a draw at `view` would blend (the views its vertices select: what
 * ibvr_frame_stats.views_wanted counts), most important first: writes min(capacity, count) indices
 * to out_views (may be NULL when capacity is 0) and the full count to *out_count. Only view->view
 * and view->projection are read. No GL call, nothing drawn or uploaded, the renderer's stats and
 * used views unchanged, so a host may ask for many cameras (a recorded path, an orbit) before
 * drawing. Its use: a texture_memory_cap of at least (the largest count + prefetch_per_draw) *
 * ibvr_asset_info.key_view_slot_bytes keeps every frame of those cameras exact (frame_complete 1)
 * once the views are resident; below the count of a frame, that frame draws some of its views from
 * the nearest resident ones (ghosting, never a failure). Failure modes: IBVR_ERROR_INVALID_ARGUMENT
 * for a NULL renderer, view or out_count, out_views NULL with capacity > 0, or a singular matrix. */
IBVR_API ibvr_result ibvr_renderer_query_views(ibvr_renderer* renderer, const ibvr_view* view, uint32_t* out_views,
                                               uint32_t capacity, uint32_t* out_count);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* IBVR_IBVR_H */
