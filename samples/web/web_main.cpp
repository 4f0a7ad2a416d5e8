// samples/web/web_main.cpp: the runtime in the browser. The same runtime sources as native, built
// with Emscripten for WebGL2 (scripts/web.sh); this file is the host: it creates the WebGL2 context
// (html5.h), keeps the asset's bytes as the page fetches them (range requests, viewer.js) in a
// sparse store that the runtime reads through an ibvr_asset_source (bytes not fetched yet read as
// pending), and exports a small C API that viewer.js calls. Nothing here renders: ibvr_renderer_draw
// does, exactly as in ibvr-render.
#include <emscripten/emscripten.h>
#include <emscripten/html5.h>
#include <ibvr/ibvr.h>

#include <GLES3/gl3.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace {

constexpr uint64_t kBlock = 64;  // the store tracks what is loaded per 64 bytes (the asset's alignment)

struct Web {
    std::vector<uint8_t> bytes;   // the asset's bytes, where loaded
    std::vector<uint8_t> loaded;  // per 64-byte block: 1 when all its bytes are loaded
    uint64_t loaded_bytes = 0;
    ibvr_asset* asset = nullptr;
    ibvr_renderer* renderer = nullptr;
    EMSCRIPTEN_WEBGL_CONTEXT_HANDLE context = 0;
    ibvr_asset_info info{};
    ibvr_frame_stats stats{};
    std::string error;       // the last failure, for the page
    std::string warnings;    // the renderer's warnings (views left out), one per line
    double camera[12] = {};  // eye, at, up, fov, width, height: written by viewer.js
    double range[2] = {};
    std::vector<uint32_t> wanted;
    uint32_t flags = 0;  // the draws' IBVR_DRAW_* (ibvrw_set_filter)
};
Web g;

ibvr_read_result readStore(void*, uint64_t offset, size_t size, void* dst) {
    if (offset > g.bytes.size() || size > g.bytes.size() - offset) return IBVR_READ_ERROR;
    const uint64_t first = offset / kBlock, last = (offset + size + kBlock - 1) / kBlock;
    for (uint64_t b = first; b < last; ++b)
        if (!g.loaded[size_t(b)]) return IBVR_READ_PENDING;
    std::memcpy(dst, g.bytes.data() + offset, size);
    return IBVR_READ_OK;
}

void logWarning(void*, ibvr_log_level level, const char* message) {
    if (level >= IBVR_LOG_WARNING && g.warnings.size() < 16384) g.warnings += std::string(message) + "\n";
}

bool cameraFromPage(ibvr_camera* c) {
    const double* p = g.camera;
    for (int i = 0; i < 3; ++i) c->eye[i] = p[i], c->at[i] = p[3 + i], c->up[i] = p[6 + i];
    c->fov_deg = p[9];
    c->ortho_height = 0;
    c->width = uint32_t(p[10]), c->height = uint32_t(p[11]);
    return c->width > 0 && c->height > 0;
}

bool viewFromPage(ibvr_view* v) {
    ibvr_camera c{};
    if (!cameraFromPage(&c)) return false;
    double n = 0, f = 0;
    *v = ibvr_view{};
    if (ibvr_asset_depth_range(g.asset, &c, &n, &f) != IBVR_SUCCESS) return false;
    if (ibvr_camera_matrices(&c, n, f, v->view, v->projection) != IBVR_SUCCESS) return false;
    v->viewport[2] = int32_t(c.width), v->viewport[3] = int32_t(c.height);
    v->flags = g.flags;
    return true;
}

}  // namespace

extern "C" {

// The store for an asset of `total` bytes (everything unloaded); its address, where the page
// copies what it fetches before calling ibvrw_loaded. Null (ibvrw_error says why) for a size this
// build cannot hold: the size comes from the server (Content-Range), so it is checked before the
// allocation (wasm32 memory is at most 2 GiB here, and an allocation failure would abort).
EMSCRIPTEN_KEEPALIVE uint8_t* ibvrw_store(double total) {
    constexpr double kMaxStore = double(uint64_t(3) << 29);  // 1.5 GiB
    if (!(total >= 0 && total <= kMaxStore)) {
        g.error = "the asset's size (" + std::to_string(uint64_t(total >= 0 ? total : 0)) +
                  " bytes) is more than this browser build holds (1.5 GiB)";
        return nullptr;
    }
    g.bytes.assign(size_t(total), 0);
    g.loaded.assign(size_t((uint64_t(total) + kBlock - 1) / kBlock), 0);
    g.loaded_bytes = 0;
    return g.bytes.data();
}

// Bytes [offset, offset + size) were copied into the store. Only whole 64-byte blocks (and the
// file's last, short one) count as loaded.
EMSCRIPTEN_KEEPALIVE void ibvrw_loaded(double offset_d, double size_d) {
    const uint64_t offset = uint64_t(offset_d), end = std::min<uint64_t>(offset + uint64_t(size_d), g.bytes.size());
    uint64_t first = (offset + kBlock - 1) / kBlock, last = end / kBlock;
    if (end == g.bytes.size()) last = g.loaded.size();
    for (uint64_t b = first; b < last; ++b)
        if (!g.loaded[size_t(b)]) {
            g.loaded[size_t(b)] = 1;
            g.loaded_bytes += std::min<uint64_t>(kBlock, g.bytes.size() - b * kBlock);
        }
}

EMSCRIPTEN_KEEPALIVE double ibvrw_loaded_bytes() { return double(g.loaded_bytes); }

// The bytes an open needs, from the first `have` bytes of the store; -1 for bytes that are no
// asset (ibvrw_error says why).
EMSCRIPTEN_KEEPALIVE double ibvrw_prefix_needed(double have) {
    uint64_t need = 0;
    ibvr_error err{};
    if (ibvr_asset_open_prefix(g.bytes.data(), size_t(std::min<double>(have, double(g.bytes.size()))), &need, &err) !=
        IBVR_SUCCESS) {
        g.error = err.message;
        return -1;
    }
    return double(need);
}

// Opens the asset from the store and creates the renderer in a WebGL2 context on `canvas` (a CSS
// selector), blending `views_per_vertex` key views per vertex (1..4; 0: the runtime's default, 4).
// 0 on success, else an ibvr_result (ibvrw_error says why).
EMSCRIPTEN_KEEPALIVE int ibvrw_open(const char* name, const char* canvas, uint32_t views_per_vertex) {
    if (g.renderer) ibvr_renderer_destroy(g.renderer);
    if (g.asset) ibvr_asset_destroy(g.asset);
    g.renderer = nullptr, g.asset = nullptr;
    g.warnings.clear();
    if (!g.context) {
        EmscriptenWebGLContextAttributes attr;
        emscripten_webgl_init_context_attributes(&attr);
        attr.majorVersion = 2;
        attr.minorVersion = 0;
        attr.alpha = false;  // the canvas shows the light field over the background, as --over does
        attr.depth = true;
        attr.antialias = false;
        attr.preserveDrawingBuffer = true;  // a screenshot shows the last frame
        g.context = emscripten_webgl_create_context(canvas, &attr);
        if (g.context <= 0) {
            g.error = "this browser gives no WebGL2 context";
            return IBVR_ERROR_GL;
        }
    }
    emscripten_webgl_make_context_current(g.context);
    ibvr_asset_source src{};
    src.struct_size = sizeof(src);
    src.read = readStore;
    src.size = g.bytes.size();
    ibvr_error err{};
    ibvr_result r = ibvr_asset_open_source(&src, name, nullptr, &g.asset, &err);
    if (r != IBVR_SUCCESS) {
        g.error = err.message;
        return r;
    }
    g.info = ibvr_asset_info{};
    g.info.struct_size = sizeof(g.info);
    ibvr_asset_get_info(g.asset, &g.info);
    ibvr_renderer_create_info ci{};
    ci.struct_size = sizeof(ci);
    ci.log = {logWarning, nullptr, IBVR_LOG_WARNING};
    ci.views_per_vertex = views_per_vertex;
    r = ibvr_renderer_create(g.asset, &ci, &g.renderer, &err);
    if (r != IBVR_SUCCESS) g.error = err.message;
    return r;
}

EMSCRIPTEN_KEEPALIVE double* ibvrw_camera() { return g.camera; }
EMSCRIPTEN_KEEPALIVE uint32_t ibvrw_view_count() { return g.info.view_count; }
EMSCRIPTEN_KEEPALIVE const float* ibvrw_bounds() { return g.info.bounds_min; }  // min[3] then max[3]

// Key camera `index` into ibvrw_camera() (the page's default view). False when there is none.
EMSCRIPTEN_KEEPALIVE int ibvrw_key_camera(uint32_t index) {
    ibvr_camera c{};
    if (!g.asset || ibvr_asset_get_camera(g.asset, index, &c) != IBVR_SUCCESS) return 0;
    for (int i = 0; i < 3; ++i) g.camera[i] = c.eye[i], g.camera[3 + i] = c.at[i], g.camera[6 + i] = c.up[i];
    g.camera[9] = c.fov_deg > 0 ? c.fov_deg : 30;
    g.camera[10] = c.width, g.camera[11] = c.height;
    return 1;
}

// The views a draw at ibvrw_camera() blends, most important first: their count; the indices at
// ibvrw_wanted_views().
EMSCRIPTEN_KEEPALIVE int ibvrw_wanted() {
    ibvr_view v;
    if (!g.renderer || !viewFromPage(&v)) return 0;
    uint32_t count = 0;
    ibvr_renderer_query_views(g.renderer, &v, nullptr, 0, &count);
    g.wanted.resize(count);
    ibvr_renderer_query_views(g.renderer, &v, g.wanted.data(), count, &count);
    return int(count);
}
EMSCRIPTEN_KEEPALIVE const uint32_t* ibvrw_wanted_views() { return g.wanted.data(); }

// Key view `index`'s bytes: offset and size at ibvrw_range_out() (two doubles).
EMSCRIPTEN_KEEPALIVE int ibvrw_range(uint32_t index) {
    uint64_t off = 0, size = 0;
    if (!g.asset || ibvr_asset_key_view_range(g.asset, index, &off, &size) != IBVR_SUCCESS) return 0;
    g.range[0] = double(off), g.range[1] = double(size);
    return 1;
}
EMSCRIPTEN_KEEPALIVE const double* ibvrw_range_out() { return g.range; }

// The key-view lookups of the draws from now on: 1 bicubic (IBVR_DRAW_CUBIC), 0 bilinear.
EMSCRIPTEN_KEEPALIVE void ibvrw_set_filter(int cubic) { g.flags = cubic ? IBVR_DRAW_CUBIC : 0u; }

// Draws at ibvrw_camera() over background (r, g, b). 1 when the frame used every view it wanted
// (frame_complete), 0 when some were pending or substituted, -1 on failure (ibvrw_error).
EMSCRIPTEN_KEEPALIVE int ibvrw_draw(double r, double gr, double b) {
    ibvr_view v;
    if (!g.renderer || !viewFromPage(&v)) return -1;
    emscripten_webgl_make_context_current(g.context);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, v.viewport[2], v.viewport[3]);
    glClearColor(float(r), float(gr), float(b), 1.0f);
    glClearDepthf(1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (ibvr_renderer_draw(g.renderer, &v) != IBVR_SUCCESS) {
        g.error = "ibvr_renderer_draw failed";
        return -1;
    }
    g.stats = ibvr_frame_stats{};
    g.stats.struct_size = sizeof(g.stats);
    ibvr_renderer_get_stats(g.renderer, &g.stats);
    return g.stats.frame_complete ? 1 : 0;
}

// The last draw's statistics: views wanted, pending, missing, resident, uploads, failed views,
// texture bytes (as doubles, for the page's stats line).
EMSCRIPTEN_KEEPALIVE const double* ibvrw_stats() {
    static double s[7];
    s[0] = g.stats.views_wanted, s[1] = g.stats.views_pending, s[2] = g.stats.views_missing;
    s[3] = g.stats.resident_views, s[4] = g.stats.uploads, s[5] = g.stats.failed_views;
    s[6] = double(g.stats.texture_bytes);
    return s;
}

// Destroys the renderer and the asset and frees the store (IbvrViewer.dispose).
EMSCRIPTEN_KEEPALIVE void ibvrw_close() {
    if (g.context) emscripten_webgl_make_context_current(g.context);
    if (g.renderer) ibvr_renderer_destroy(g.renderer);
    if (g.asset) ibvr_asset_destroy(g.asset);
    g.renderer = nullptr, g.asset = nullptr;
    if (g.context) emscripten_webgl_destroy_context(g.context);
    g.context = 0;
    std::vector<uint8_t>().swap(g.bytes);
    std::vector<uint8_t>().swap(g.loaded);
}

EMSCRIPTEN_KEEPALIVE const char* ibvrw_error() { return g.error.c_str(); }
EMSCRIPTEN_KEEPALIVE const char* ibvrw_warnings() { return g.warnings.c_str(); }

}  // extern "C"
