// samples/render/headless_egl.h: a headless OpenGL ES 3 context through EGL, and an offscreen
// framebuffer to render into and read back. Header-only so that ibvr-render, the runtime tests and
// the benchmarks share it. This is host-application code: the runtime itself never creates
// contexts.
//
// Display choice: EGL_MESA_platform_surfaceless first (Mesa: the GPU's driver where there is one,
// llvmpipe where there is none), then EGL_EXT_platform_device (NVIDIA's and Mesa's device
// enumeration), then the default display. The context is made current without a surface
// (EGL_KHR_surfaceless_context); rendering goes to a framebuffer object.
#pragma once

#include "../common/keep_libraries_mapped.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace ibvr::samples {

// Owners of EGL or GL objects: neither copyable nor movable.
struct NoCopy {
    NoCopy() = default;
    NoCopy(const NoCopy&) = delete;
    NoCopy& operator=(const NoCopy&) = delete;
};

class HeadlessGl : NoCopy {
public:
    ~HeadlessGl() {
        if (m_display != EGL_NO_DISPLAY) {
            keepLibrariesMappedForLeakCheck();  // eglTerminate unloads the driver
            eglMakeCurrent(m_display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
            if (m_context != EGL_NO_CONTEXT) eglDestroyContext(m_display, m_context);
            eglTerminate(m_display);
        }
    }

    // Creates an OpenGL ES 3.0+ context and makes it current on this thread.
    bool init(std::string* error) {
        const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        auto has = [](const char* list, const char* ext) {
            if (!list) return false;
            const size_t n = std::strlen(ext);
            for (const char* p = std::strstr(list, ext); p; p = std::strstr(p + 1, ext))
                if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
            return false;
        };
        auto get_platform_display =
            reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
        EGLint major = 0, minor = 0;
        if (get_platform_display && has(client, "EGL_MESA_platform_surfaceless")) {
            m_display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
            if (m_display != EGL_NO_DISPLAY && !eglInitialize(m_display, &major, &minor)) m_display = EGL_NO_DISPLAY;
        }
        if (m_display == EGL_NO_DISPLAY && get_platform_display && has(client, "EGL_EXT_platform_device")) {
            auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
            EGLDeviceEXT devices[16];
            EGLint count = 0;
            if (query_devices && query_devices(16, devices, &count))
                for (EGLint i = 0; i < count && m_display == EGL_NO_DISPLAY; ++i) {
                    m_display = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
                    if (m_display != EGL_NO_DISPLAY && !eglInitialize(m_display, &major, &minor))
                        m_display = EGL_NO_DISPLAY;
                }
        }
        if (m_display == EGL_NO_DISPLAY) {
            m_display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
            if (m_display != EGL_NO_DISPLAY && !eglInitialize(m_display, &major, &minor)) m_display = EGL_NO_DISPLAY;
        }
        if (m_display == EGL_NO_DISPLAY) return fail(error, "no EGL display could be initialised");
        if (!eglBindAPI(EGL_OPENGL_ES_API)) return fail(error, "eglBindAPI(EGL_OPENGL_ES_API) failed");
        const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_NONE};
        EGLConfig config = nullptr;
        EGLint configs = 0;
        eglChooseConfig(m_display, config_attribs, &config, 1, &configs);
        const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
        m_context =
            eglCreateContext(m_display, configs > 0 ? config : EGLConfig(nullptr), EGL_NO_CONTEXT, context_attribs);
        if (m_context == EGL_NO_CONTEXT) return fail(error, "eglCreateContext for OpenGL ES 3.0 failed");
        if (!eglMakeCurrent(m_display, EGL_NO_SURFACE, EGL_NO_SURFACE, m_context))
            return fail(error, "eglMakeCurrent without a surface failed (EGL_KHR_surfaceless_context missing?)");
        return true;
    }

    // For ibvr_renderer_create_info::get_proc_address.
    static void (*getProcAddress(const char* name))(void) { return eglGetProcAddress(name); }

    std::string description() const {
        const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
        const char* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
        return std::string(r ? r : "?") + ", " + (v ? v : "?");
    }

private:
    bool fail(std::string* error, const char* what) {
        if (error) *error = std::string("EGL: ") + what + " (error 0x" + hex(eglGetError()) + ")";
        return false;
    }
    static std::string hex(EGLint v) {
        char b[16];
        std::snprintf(b, sizeof(b), "%04x", unsigned(v));
        return b;
    }
    EGLDisplay m_display = EGL_NO_DISPLAY;
    EGLContext m_context = EGL_NO_CONTEXT;
};

// An RGBA8 colour + 24-bit depth framebuffer object.
class OffscreenFramebuffer : NoCopy {
public:
    ~OffscreenFramebuffer() {
        if (m_fbo) glDeleteFramebuffers(1, &m_fbo);
        if (m_color) glDeleteRenderbuffers(1, &m_color);
        if (m_depth) glDeleteRenderbuffers(1, &m_depth);
    }

    bool create(uint32_t width, uint32_t height, std::string* error) {
        m_width = width;
        m_height = height;
        glGenRenderbuffers(1, &m_color);
        glBindRenderbuffer(GL_RENDERBUFFER, m_color);
        glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, GLsizei(width), GLsizei(height));
        glGenRenderbuffers(1, &m_depth);
        glBindRenderbuffer(GL_RENDERBUFFER, m_depth);
        glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, GLsizei(width), GLsizei(height));
        glGenFramebuffers(1, &m_fbo);
        glBindFramebuffer(GL_FRAMEBUFFER, m_fbo);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, m_color);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, m_depth);
        if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            if (error)
                *error = "framebuffer of " + std::to_string(width) + "x" + std::to_string(height) + " is incomplete";
            return false;
        }
        glViewport(0, 0, GLsizei(width), GLsizei(height));
        return true;
    }

    void bind() const {
        glBindFramebuffer(GL_FRAMEBUFFER, m_fbo);
        glViewport(0, 0, GLsizei(m_width), GLsizei(m_height));
    }

    // RGBA8 pixels, row 0 = TOP (the contract's convention; GL's row 0 is the bottom).
    std::vector<uint8_t> readTopDown() const {
        std::vector<uint8_t> gl_rows(size_t(m_width) * m_height * 4), out(gl_rows.size());
        glBindFramebuffer(GL_READ_FRAMEBUFFER, m_fbo);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, GLsizei(m_width), GLsizei(m_height), GL_RGBA, GL_UNSIGNED_BYTE, gl_rows.data());
        const size_t row = size_t(m_width) * 4;
        for (uint32_t y = 0; y < m_height; ++y)
            std::memcpy(&out[size_t(y) * row], &gl_rows[size_t(m_height - 1 - y) * row], row);
        return out;
    }

    uint32_t width() const { return m_width; }
    uint32_t height() const { return m_height; }

private:
    GLuint m_fbo = 0, m_color = 0, m_depth = 0;
    uint32_t m_width = 0, m_height = 0;
};

}  // namespace ibvr::samples
