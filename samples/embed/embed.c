/* samples/embed/embed.c: the smallest host app that embeds ibvr. It owns the window and the GL
 * context, draws a scene of its own (a ground grid and an opaque box, writing depth), then lets the
 * runtime draw the light field into the same framebuffer, depth-tested against the host's scene and
 * composited premultiplied over it.   Usage: ibvr-embed ASSET.olf [--frames N]                     */
#define GLFW_INCLUDE_NONE
#include <GLES3/gl3.h>
#include <GLFW/glfw3.h>
#include <ibvr/ibvr.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char* kVS =
    "#version 300 es\nlayout(location=0) in vec3 p; uniform mat4 mvp;\n"
    "void main() { gl_Position = mvp * vec4(p, 1.0); }\n";
static const char* kFS =
    "#version 300 es\nprecision mediump float; uniform vec3 color; out vec4 o;\n"
    "void main() { o = vec4(color, 1.0); }\n";

static GLuint shader(GLenum type, const char* src) {
    GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &src, NULL);
    glCompileShader(s);
    return s;
}

static void mul(const float a[16], const float b[16], float o[16]) { /* o = a * b, column-major */
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            o[c * 4 + r] = 0;
            for (int k = 0; k < 4; ++k) o[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
        }
}

int main(int argc, char** argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: ibvr-embed ASSET.olf [--frames N]\n");
        return 1;
    }
    int frames = argc >= 4 && strcmp(argv[2], "--frames") == 0 ? atoi(argv[3]) : -1;
    ibvr_asset* asset = NULL;
    ibvr_error err;
    if (ibvr_asset_open_file(argv[1], NULL, &asset, &err) != IBVR_SUCCESS) { /* no GL needed yet */
        fprintf(stderr, "ibvr-embed: %s\n", err.message);
        return 1;
    }
    ibvr_asset_info info;
    ibvr_asset_get_info(asset, &info);
    if (!glfwInit()) {
        fprintf(stderr, "ibvr-embed: no display\n");
        ibvr_asset_destroy(asset);
        return 1;
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_ES_API);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 0);
    GLFWwindow* window = glfwCreateWindow(640, 480, "ibvr embed", NULL, NULL);
    if (!window) {
        fprintf(stderr, "ibvr-embed: no GLES 3 context\n");
        glfwTerminate();
        return 1;
    }
    glfwMakeContextCurrent(window);
    glfwSwapInterval(1);

    ibvr_renderer_create_info rinfo = {0}; /* zeroed = defaults */
    rinfo.get_proc_address = (ibvr_get_proc_address_fn)glfwGetProcAddress;
    ibvr_renderer* renderer = NULL;
    if (ibvr_renderer_create(asset, &rinfo, &renderer, &err) != IBVR_SUCCESS) {
        fprintf(stderr, "ibvr-embed: %s\n", err.message);
        return 1;
    }

    /* The host's scene, placed from the proxy's bounds: a grid under it and a box beside it. */
    float lo[3], hi[3], c[3], r = 0;
    for (int i = 0; i < 3; ++i) {
        lo[i] = info.bounds_min[i];
        hi[i] = info.bounds_max[i];
        c[i] = 0.5f * (lo[i] + hi[i]);
        r += (hi[i] - lo[i]) * (hi[i] - lo[i]);
    }
    r = 0.5f * sqrtf(r);
    float scene[44 * 3 + 36 * 3];
    int n = 0;
    for (int k = 0; k <= 10; ++k) { /* 22 grid lines of 2 vertices at z = box bottom */
        float t = -r + 2 * r * k / 10.0f;
        float seg[12] = {c[0] + t, c[1] - r, lo[2], c[0] + t, c[1] + r, lo[2],
                         c[0] - r, c[1] + t, lo[2], c[0] + r, c[1] + t, lo[2]};
        memcpy(&scene[n * 3], seg, sizeof seg);
        n += 4;
    }
    static const int kCube[36] = {0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
                                  2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
    for (int k = 0; k < 36; ++k) { /* a box of side r/2 at +x of the asset */
        int v = kCube[k];
        scene[n * 3 + 0] = c[0] + 1.2f * r + ((v & 1) ? 0.25f : -0.25f) * r;
        scene[n * 3 + 1] = c[1] + ((v & 2) ? 0.25f : -0.25f) * r;
        scene[n * 3 + 2] = lo[2] + ((v & 4) ? 0.5f : 0.0f) * r;
        ++n;
    }
    GLuint prog = glCreateProgram(), vao, vbo;
    glAttachShader(prog, shader(GL_VERTEX_SHADER, kVS));
    glAttachShader(prog, shader(GL_FRAGMENT_SHADER, kFS));
    glLinkProgram(prog);
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, sizeof scene, scene, GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, 0);

    for (int frame = 0; !glfwWindowShouldClose(window) && frame != frames; ++frame) {
        int w, h;
        glfwGetFramebufferSize(window, &w, &h);
        double a = glfwGetTime() * 0.3;
        ibvr_camera cam = {{c[0] + 3.2 * r * cos(a), c[1] + 3.2 * r * sin(a), c[2] + 1.2 * r},
                           {c[0], c[1], c[2]},
                           {0, 0, 1},
                           40.0,
                           0.0,
                           (uint32_t)w,
                           (uint32_t)h};
        ibvr_view view = {0};
        ibvr_camera_matrices(&cam, 0.1 * r, 10.0 * r, view.view, view.projection);
        float mvp[16];
        mul(view.projection, view.view, mvp);

        glViewport(0, 0, w, h);
        glClearColor(0.15f, 0.16f, 0.2f, 1.0f);
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glEnable(GL_DEPTH_TEST); /* the host's scene writes depth ... */
        glUseProgram(prog);
        glBindVertexArray(vao);
        glUniformMatrix4fv(glGetUniformLocation(prog, "mvp"), 1, GL_FALSE, mvp);
        glUniform3f(glGetUniformLocation(prog, "color"), 0.5f, 0.5f, 0.55f);
        glDrawArrays(GL_LINES, 0, 44);
        glUniform3f(glGetUniformLocation(prog, "color"), 0.8f, 0.35f, 0.2f);
        glDrawArrays(GL_TRIANGLES, 44, 36);
        /* ... and the light field is tested against it, composited over it, state restored. */
        if (ibvr_renderer_draw(renderer, &view) != IBVR_SUCCESS) fprintf(stderr, "ibvr-embed: draw failed\n");
        glfwSwapBuffers(window);
        glfwPollEvents();
    }
    ibvr_renderer_destroy(renderer); /* with its context still current */
    glfwDestroyWindow(window);
    glfwTerminate();
    ibvr_asset_destroy(asset);
    return 0;
}
