// ibvr/ibvr.hpp: a header-only, move-only C++ wrapper over the C API in ibvr.h. It adds RAII
// ownership and std::string messages and nothing else: every rule of ibvr.h (preconditions, GL
// context, thread safety, lifetimes: an Asset must outlive its Renderers) applies unchanged.
// It covers the whole C API. No exceptions are thrown (beyond std::bad_alloc from the vectors of
// usedViews and queryViews); functions that can fail return ibvr_result as the C API does, [[nodiscard]].
#pragma once

#include <ibvr/ibvr.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ibvr {

namespace detail {
template <typename T, void (*Destroy)(T*)>
class Handle {
public:
    Handle() noexcept = default;
    explicit Handle(T* p) noexcept : m_p(p) {}
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    Handle(Handle&& o) noexcept : m_p(std::exchange(o.m_p, nullptr)) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            reset();
            m_p = std::exchange(o.m_p, nullptr);
        }
        return *this;
    }
    ~Handle() { reset(); }
    void reset() noexcept {
        if (m_p) Destroy(m_p);
        m_p = nullptr;
    }
    T* get() const noexcept { return m_p; }
    T* release() noexcept { return std::exchange(m_p, nullptr); }
    explicit operator bool() const noexcept { return m_p != nullptr; }

private:
    T* m_p = nullptr;
};
}  // namespace detail

// The library as linked (ibvr_version, ibvr_version_string), result names, camera matrices.
inline uint32_t version() noexcept { return ibvr_version(); }
inline const char* versionString() noexcept { return ibvr_version_string(); }
inline const char* resultString(ibvr_result r) noexcept { return ibvr_result_string(r); }
[[nodiscard]] inline ibvr_result cameraMatrices(const ibvr_camera& camera, double near_z, double far_z, float view[16],
                                                float projection[16]) noexcept {
    return ibvr_camera_matrices(&camera, near_z, far_z, view, projection);
}

// Every accessor that can fail returns the C API's ibvr_result ([[nodiscard]]) and fills an out
// parameter, as the C API does: nothing is dropped silently.
class Asset : public detail::Handle<ibvr_asset, ibvr_asset_destroy> {
public:
    using Handle::Handle;

    static ibvr_result openFile(const std::string& path, Asset* out, std::string* message = nullptr,
                                const ibvr_asset_open_info* info = nullptr) {
        ibvr_asset* a = nullptr;
        ibvr_error err{};
        const ibvr_result r = ibvr_asset_open_file(path.c_str(), info, &a, &err);
        return finish(r, a, err, out, message);
    }
    static ibvr_result openMemory(const void* data, size_t size, const std::string& name, Asset* out,
                                  std::string* message = nullptr, const ibvr_asset_open_info* info = nullptr) {
        ibvr_asset* a = nullptr;
        ibvr_error err{};
        const ibvr_result r = ibvr_asset_open_memory(data, size, name.c_str(), info, &a, &err);
        return finish(r, a, err, out, message);
    }

    // `source` is copied; its `user` must outlive the asset (ibvr_asset_open_source).
    static ibvr_result openSource(const ibvr_asset_source& source, const std::string& name, Asset* out,
                                  std::string* message = nullptr, const ibvr_asset_open_info* info = nullptr) {
        ibvr_asset* a = nullptr;
        ibvr_error err{};
        const ibvr_result r = ibvr_asset_open_source(&source, name.c_str(), info, &a, &err);
        return finish(r, a, err, out, message);
    }
    // The bytes [0, *out_needed) an open from a source reads, from the first `size` bytes.
    [[nodiscard]] static ibvr_result openPrefix(const void* data, size_t size, uint64_t* out_needed,
                                                std::string* message = nullptr) {
        ibvr_error err{};
        const ibvr_result r = ibvr_asset_open_prefix(data, size, out_needed, &err);
        if (message) *message = r == IBVR_SUCCESS ? std::string() : std::string(err.message);
        return r;
    }
    [[nodiscard]] ibvr_result keyViewRange(uint32_t index, uint64_t* out_offset, uint64_t* out_size) const {
        return ibvr_asset_key_view_range(get(), index, out_offset, out_size);
    }

    // *out with struct_size = sizeof(ibvr_asset_info) (this header's layout).
    [[nodiscard]] ibvr_result info(ibvr_asset_info* out) const {
        ibvr_asset_info i{};
        i.struct_size = sizeof i;
        const ibvr_result r = ibvr_asset_get_info(get(), &i);
        if (r == IBVR_SUCCESS && out) *out = i;
        return out ? r : IBVR_ERROR_INVALID_ARGUMENT;
    }
    [[nodiscard]] ibvr_result camera(uint32_t index, ibvr_camera* out) const {
        return ibvr_asset_get_camera(get(), index, out);
    }
    [[nodiscard]] ibvr_result proxy(ibvr_proxy_mesh* out) const { return ibvr_asset_get_proxy(get(), out); }
    [[nodiscard]] ibvr_result depthRange(const ibvr_camera& camera, double* out_near, double* out_far) const {
        return ibvr_asset_depth_range(get(), &camera, out_near, out_far);
    }
    // NULL only for a NULL asset (see ibvr_asset_metadata_json).
    const char* metadataJson() const { return ibvr_asset_metadata_json(get()); }

private:
    static ibvr_result finish(ibvr_result r, ibvr_asset* a, const ibvr_error& err, Asset* out, std::string* message) {
        if (out)
            *out = Asset(a);
        else
            ibvr_asset_destroy(a);
        if (message) *message = r == IBVR_SUCCESS ? std::string() : std::string(err.message);
        return r;
    }
};

class Renderer : public detail::Handle<ibvr_renderer, ibvr_renderer_destroy> {
public:
    using Handle::Handle;

    // Precondition: a GL context is current (see ibvr_renderer_create).
    static ibvr_result create(const Asset& asset, Renderer* out, std::string* message = nullptr,
                              const ibvr_renderer_create_info* info = nullptr) {
        ibvr_renderer* r = nullptr;
        ibvr_error err{};
        const ibvr_result res = ibvr_renderer_create(asset.get(), info, &r, &err);
        if (out)
            *out = Renderer(r);
        else
            ibvr_renderer_destroy(r);
        if (message) *message = res == IBVR_SUCCESS ? std::string() : std::string(err.message);
        return res;
    }

    [[nodiscard]] ibvr_result draw(const ibvr_view& view) { return ibvr_renderer_draw(get(), &view); }
    // *out with struct_size = sizeof(ibvr_frame_stats) (this header's layout).
    [[nodiscard]] ibvr_result stats(ibvr_frame_stats* out) const {
        if (!out) return IBVR_ERROR_INVALID_ARGUMENT;
        *out = ibvr_frame_stats{};
        out->struct_size = sizeof *out;
        return ibvr_renderer_get_stats(get(), out);
    }
    // The views the last draw blended (ibvr_renderer_get_used_views), all of them.
    [[nodiscard]] ibvr_result usedViews(std::vector<uint32_t>* out) const {
        if (!out) return IBVR_ERROR_INVALID_ARGUMENT;
        uint32_t count = 0;
        ibvr_result r = ibvr_renderer_get_used_views(get(), nullptr, 0, &count);
        if (r != IBVR_SUCCESS) return r;
        out->resize(count);
        r = ibvr_renderer_get_used_views(get(), out->data(), count, &count);
        out->resize(r == IBVR_SUCCESS ? std::min<size_t>(count, out->size()) : 0);
        return r;
    }
    // The views a draw at `v` would blend, most important first (ibvr_renderer_query_views).
    [[nodiscard]] ibvr_result queryViews(const ibvr_view& v, std::vector<uint32_t>* out) {
        if (!out) return IBVR_ERROR_INVALID_ARGUMENT;
        uint32_t count = 0;
        ibvr_result r = ibvr_renderer_query_views(get(), &v, nullptr, 0, &count);
        if (r != IBVR_SUCCESS) return r;
        out->resize(count);
        r = ibvr_renderer_query_views(get(), &v, out->data(), count, &count);
        out->resize(r == IBVR_SUCCESS ? std::min<size_t>(count, out->size()) : 0);
        return r;
    }
};

}  // namespace ibvr
