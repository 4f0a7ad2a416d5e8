// ibvr/ibvr.hpp: a header-only, move-only C++ wrapper over the C API in ibvr.h. It adds RAII
// ownership and std::string messages and nothing else: every rule of ibvr.h (preconditions, GL
// context, thread safety, lifetimes: an Asset must outlive its Renderers) applies unchanged.
// No exceptions are thrown; functions return ibvr_result as the C API does.
#pragma once

#include <ibvr/ibvr.h>

#include <string>
#include <utility>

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

    ibvr_asset_info info() const {
        ibvr_asset_info i{};
        i.struct_size = sizeof i;
        ibvr_asset_get_info(get(), &i);
        return i;
    }
    ibvr_camera camera(uint32_t index) const {
        ibvr_camera c{};
        ibvr_asset_get_camera(get(), index, &c);
        return c;
    }
    ibvr_proxy_mesh proxy() const {
        ibvr_proxy_mesh m{};
        ibvr_asset_get_proxy(get(), &m);
        return m;
    }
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

    ibvr_result draw(const ibvr_view& view) { return ibvr_renderer_draw(get(), &view); }
    ibvr_frame_stats stats() const {
        ibvr_frame_stats s{};
        s.struct_size = sizeof s;
        ibvr_renderer_get_stats(get(), &s);
        return s;
    }
};

}  // namespace ibvr
