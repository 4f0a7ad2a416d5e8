/* samples/headless/headless.c: a plain C host without a window. It makes its own OpenGL ES 3
 * context through EGL (Mesa's surfaceless platform, else the default display), renders one key
 * view of an asset at that view's own camera into a framebuffer object of its own, and writes the
 * premultiplied colour as a binary PPM: the image over black, which is what
 * `ibvr-render ASSET --eye .. --over 0,0,0` writes for the same camera. It builds with nothing but
 * the installed SDK's pkg-config file and EGL:
 *     cc headless.c $(pkg-config --cflags --libs ibvr-runtime) -lEGL -o ibvr-headless
 * Usage: ibvr-headless ASSET.olf VIEW OUT.ppm   (prints the camera and the frame's stats)          */
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>
#include <ibvr/ibvr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(const char* what, const char* detail) {
    fprintf(stderr, "ibvr-headless: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

/* An OpenGL ES 3 context current without a surface; EGL_NO_DISPLAY on failure. */
static EGLDisplay makeContext(EGLContext* out_context) {
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLint major = 0, minor = 0;
    if (get_platform_display && client && strstr(client, "EGL_MESA_platform_surfaceless")) {
        display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
        if (display != EGL_NO_DISPLAY && !eglInitialize(display, &major, &minor)) display = EGL_NO_DISPLAY;
    }
    if (display == EGL_NO_DISPLAY) {
        display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
        if (display != EGL_NO_DISPLAY && !eglInitialize(display, &major, &minor)) return EGL_NO_DISPLAY;
    }
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_NONE};
    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
    EGLConfig config = NULL;
    EGLint configs = 0;
    if (!eglBindAPI(EGL_OPENGL_ES_API)) return EGL_NO_DISPLAY;
    eglChooseConfig(display, config_attribs, &config, 1, &configs);
    *out_context = eglCreateContext(display, configs > 0 ? config : NULL, EGL_NO_CONTEXT, context_attribs);
    if (*out_context == EGL_NO_CONTEXT || !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, *out_context)) {
        eglTerminate(display);
        return EGL_NO_DISPLAY;
    }
    return display;
}

/* Writes the RGB of GL's bottom-up RGBA rows top row first (the camera convention). */
static int writePpm(const char* path, const unsigned char* rgba, int w, int h) {
    FILE* f = fopen(path, "wb");
    if (!f) return 0;
    fprintf(f, "P6\n%d %d\n255\n", w, h);
    for (int y = h - 1; y >= 0; --y)
        for (int x = 0; x < w; ++x) fwrite(&rgba[((size_t)y * w + x) * 4], 1, 3, f);
    return fclose(f) == 0;
}

int main(int argc, char** argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: ibvr-headless ASSET.olf VIEW OUT.ppm\n");
        return 2;
    }
    const char* out_path = argv[3];
    char* end = NULL;
    const unsigned long view_index = strtoul(argv[2], &end, 10);
    if (!*argv[2] || *end) return fail("VIEW is not a key-view index", argv[2]);

    ibvr_asset* asset = NULL;
    ibvr_error err;
    if (ibvr_asset_open_file(argv[1], NULL, &asset, &err) != IBVR_SUCCESS) return fail(err.message, NULL);
    ibvr_camera cam;
    if (ibvr_asset_get_camera(asset, (uint32_t)view_index, &cam) != IBVR_SUCCESS) {
        ibvr_asset_destroy(asset);
        return fail("VIEW is not a key view of the asset", argv[2]);
    }
    const int w = (int)cam.width, h = (int)cam.height;

    EGLContext context = EGL_NO_CONTEXT;
    EGLDisplay display = makeContext(&context);
    if (display == EGL_NO_DISPLAY) {
        ibvr_asset_destroy(asset);
        return fail("no OpenGL ES 3 context through EGL", NULL);
    }
    /* The host's framebuffer: RGBA8 colour and 24-bit depth, cleared to transparent black. */
    GLuint fbo = 0, rb[2] = {0, 0};
    glGenRenderbuffers(2, rb);
    glBindRenderbuffer(GL_RENDERBUFFER, rb[0]);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glBindRenderbuffer(GL_RENDERBUFFER, rb[1]);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    glViewport(0, 0, w, h);
    glClearColor(0, 0, 0, 0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    int status = 1;
    ibvr_renderer* renderer = NULL;
    ibvr_view view;
    memset(&view, 0, sizeof view);
    double near_z = 0, far_z = 0;
    if (ibvr_renderer_create(asset, NULL, &renderer, &err) != IBVR_SUCCESS) {
        fail(err.message, NULL);
    } else if (ibvr_asset_depth_range(asset, &cam, &near_z, &far_z) != IBVR_SUCCESS ||
               ibvr_camera_matrices(&cam, near_z, far_z, view.view, view.projection) != IBVR_SUCCESS) {
        fail("the key view's camera is degenerate", NULL);
    } else if (ibvr_renderer_draw(renderer, &view) != IBVR_SUCCESS) {
        fail("ibvr_renderer_draw failed", NULL);
    } else {
        unsigned char* rgba = malloc((size_t)w * h * 4);
        ibvr_frame_stats stats;
        memset(&stats, 0, sizeof stats);
        stats.struct_size = sizeof stats;
        ibvr_renderer_get_stats(renderer, &stats);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        if (rgba) glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
        if (!rgba || !writePpm(out_path, rgba, w, h)) {
            fail("cannot write", out_path);
        } else {
            printf(
                "view %lu: eye %.17g,%.17g,%.17g at %.17g,%.17g,%.17g up %.17g,%.17g,%.17g fov %.17g ortho %.17g "
                "size %dx%d\n",
                view_index, cam.eye[0], cam.eye[1], cam.eye[2], cam.at[0], cam.at[1], cam.at[2], cam.up[0], cam.up[1],
                cam.up[2], cam.fov_deg, cam.ortho_height, w, h);
            printf("views_wanted=%u views_used=%u frame_complete=%u slot_count=%u\n", stats.views_wanted,
                   stats.views_used, stats.frame_complete, stats.slot_count);
            status = 0;
        }
        free(rgba);
    }
    ibvr_renderer_destroy(renderer); /* with the context current */
    glDeleteFramebuffers(1, &fbo);
    glDeleteRenderbuffers(2, rb);
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display, context);
    eglTerminate(display);
    ibvr_asset_destroy(asset);
    return status;
}
