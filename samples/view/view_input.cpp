// samples/view/view_input.cpp: the window, mouse and keyboard, and screenshots (viewer.h).
#include "viewer.h"

#include <ibvr/formats/rayslices.h>

#define GLFW_INCLUDE_NONE
#include <GLES3/gl3.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

namespace ibvr::view {

namespace {

Viewer* viewerOf(GLFWwindow* w) { return static_cast<Viewer*>(glfwGetWindowUserPointer(w)); }

void onScroll(GLFWwindow* w, double, double dy) {
    Viewer* v = viewerOf(w);
    if (ImGui::GetIO().WantCaptureMouse) return;
    v->camera = zoom(v->camera, dy, v->min_distance, v->max_distance);
}

void onMouseButton(GLFWwindow* w, int button, int action, int) {
    Viewer* v = viewerOf(w);
    if (action == GLFW_PRESS && ImGui::GetIO().WantCaptureMouse) return;
    glfwGetCursorPos(w, &v->last_x, &v->last_y);
    const bool down = action == GLFW_PRESS;
    if (button == GLFW_MOUSE_BUTTON_LEFT) v->dragging_orbit = down;
    if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) v->dragging_pan = down;
}

void onCursor(GLFWwindow* w, double x, double y) {
    Viewer* v = viewerOf(w);
    const double dx = x - v->last_x, dy = y - v->last_y;
    v->last_x = x;
    v->last_y = y;
    if (v->dragging_orbit) v->camera = orbit(v->camera, dx, dy);
    if (v->dragging_pan) {
        int ww = 0, wh = 0;
        glfwGetWindowSize(w, &ww, &wh);  // cursor deltas are in window (not framebuffer) units
        v->camera = pan(v->camera, dx, dy, double(std::max(wh, 1)));
    }
}

void onKey(GLFWwindow* w, int key, int, int action, int) {
    Viewer* v = viewerOf(w);
    if (action != GLFW_PRESS || ImGui::GetIO().WantCaptureKeyboard) return;
    switch (key) {
        case GLFW_KEY_R: v->camera = v->home; break;
        case GLFW_KEY_S:
            v->want_screenshot = true;
            v->screenshot_path = nextScreenshotName(*v);
            break;
        case GLFW_KEY_W: v->show_wireframe = !v->show_wireframe; break;
        case GLFW_KEY_C: v->show_cameras = !v->show_cameras; break;
        case GLFW_KEY_H: v->show_stats = !v->show_stats; break;
        case GLFW_KEY_P: v->clip.open = !v->clip.open; break;
        case GLFW_KEY_D: v->depth_correction = !v->depth_correction; break;
        case GLFW_KEY_B: v->cubic = !v->cubic; break;
        case GLFW_KEY_ESCAPE:
        case GLFW_KEY_Q: glfwSetWindowShouldClose(w, GLFW_TRUE); break;
        default: break;
    }
}

}  // namespace

bool createWindow(const Options& o, int width, int height, Viewer* v, std::string* error) {
    glfwWindowHint(GLFW_SCALE_TO_MONITOR, GLFW_TRUE);
    glfwWindowHint(GLFW_SRGB_CAPABLE, GLFW_FALSE);
    glfwWindowHint(GLFW_ALPHA_BITS, 8);
    glfwWindowHint(GLFW_DEPTH_BITS, 24);
    if (!o.screenshot.empty()) glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
    struct Attempt {
        const char* name;
        int api, major, minor, profile;
        const char* glsl;
    };
    const Attempt attempts[] = {
        {"OpenGL ES 3.0", GLFW_OPENGL_ES_API, 3, 0, 0, "#version 300 es"},
        {"OpenGL 3.3 core", GLFW_OPENGL_API, 3, 3, GLFW_OPENGL_CORE_PROFILE, "#version 330 core"},
    };
    for (const Attempt& a : attempts) {
        if (o.gl == "es" && a.api != GLFW_OPENGL_ES_API) continue;
        if (o.gl == "core" && a.api != GLFW_OPENGL_API) continue;
        glfwWindowHint(GLFW_CLIENT_API, a.api);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, a.major);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, a.minor);
        glfwWindowHint(GLFW_OPENGL_PROFILE, a.profile ? a.profile : GLFW_OPENGL_ANY_PROFILE);
        glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, a.profile ? GLFW_TRUE : GLFW_FALSE);
        const std::string title = "ibvr-view: " + std::filesystem::path(o.asset).filename().string();
        v->window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
        if (!v->window) continue;
        glfwMakeContextCurrent(v->window);
        v->gl_description = std::string(a.name) + " (" + reinterpret_cast<const char*>(glGetString(GL_RENDERER)) + ")";
        v->overlay.glsl_version = a.glsl;
        return true;
    }
    const char* desc = nullptr;
    glfwGetError(&desc);
    *error = std::string("cannot create a GL window (") + (desc ? desc : "no GLES 3.0 or GL 3.3 context") + ")";
    return false;
}

void installCallbacks(Viewer* v) {
    glfwSetWindowUserPointer(v->window, v);
    // Ours after ImGui's (installed with chaining off, so we forward explicitly).
    glfwSetScrollCallback(v->window, [](GLFWwindow* w, double x, double y) {
        ImGui_ImplGlfw_ScrollCallback(w, x, y);
        onScroll(w, x, y);
    });
    glfwSetMouseButtonCallback(v->window, [](GLFWwindow* w, int b, int a, int m) {
        ImGui_ImplGlfw_MouseButtonCallback(w, b, a, m);
        onMouseButton(w, b, a, m);
    });
    glfwSetCursorPosCallback(v->window, onCursor);  // ImGui 1.86 polls the cursor itself
    glfwSetKeyCallback(v->window, [](GLFWwindow* w, int k, int s, int a, int m) {
        ImGui_ImplGlfw_KeyCallback(w, k, s, a, m);
        onKey(w, k, s, a, m);
    });
    glfwSetCharCallback(v->window, ImGui_ImplGlfw_CharCallback);
}

std::string nextScreenshotName(Viewer& v) {
    for (;;) {
        char name[64];
        std::snprintf(name, sizeof name, "ibvr-view-%04d.png", v.screenshot_counter++);
        if (!std::filesystem::exists(name)) return name;
    }
}

bool saveScreenshot(int width, int height, const std::string& path, std::string* error) {
    std::vector<uint8_t> pixels(size_t(width) * size_t(height) * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, pixels.data());
    formats::ImageRGBA image;
    image.width = uint32_t(width);
    image.height = uint32_t(height);
    image.rgba.resize(pixels.size());
    for (int j = 0; j < height; ++j) {
        // GL's row 0 is the bottom; the image's row 0 is the top.
        const uint8_t* src = &pixels[size_t(height - 1 - j) * size_t(width) * 4];
        float* dst = &image.rgba[size_t(j) * size_t(width) * 4];
        for (int i = 0; i < width; ++i) {
            for (int c = 0; c < 3; ++c) dst[4 * i + c] = float(src[4 * i + c]) / 255.0f;
            dst[4 * i + 3] = 1.0f;  // the window is opaque: the background is already in
        }
    }
    const float black[3] = {0, 0, 0};
    formats::Status s = formats::writePngOver(path, image, black);
    if (!s.ok()) *error = s.message;
    return s.ok();
}

}  // namespace ibvr::view
