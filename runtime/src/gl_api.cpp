// runtime/src/gl_api.cpp: see gl_api.h.
#include "gl_api.h"

#include <cstdio>

namespace ibvr::runtime {

bool loadGlApi(GetProcAddress get_proc_address, GlApi* api, std::string* missing) {
    if (get_proc_address) {
#define IBVR_GL_LOAD(type, name)                                 \
    api->name = reinterpret_cast<type>(get_proc_address(#name)); \
    if (!api->name) {                                            \
        *missing = #name;                                        \
        return false;                                            \
    }
        IBVR_GL_FUNCTIONS(IBVR_GL_LOAD)
#undef IBVR_GL_LOAD
    } else {
#define IBVR_GL_LINKED(type, name) api->name = &::name;
        IBVR_GL_FUNCTIONS(IBVR_GL_LINKED)
#undef IBVR_GL_LINKED
    }
    return true;
}

std::string glHex(GLenum value) {
    char b[16];
    std::snprintf(b, sizeof(b), "0x%04x", unsigned(value));
    return b;
}

std::string glErrorMessage(GLenum error) { return "GL error " + glHex(error); }

void setTextureSampling(const GlApi& gl, GLenum target, GLint filter) {
    gl.glTexParameteri(target, GL_TEXTURE_MIN_FILTER, filter);
    gl.glTexParameteri(target, GL_TEXTURE_MAG_FILTER, filter);
    gl.glTexParameteri(target, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl.glTexParameteri(target, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    gl.glTexParameteri(target, GL_TEXTURE_BASE_LEVEL, 0);
    gl.glTexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
}

}  // namespace ibvr::runtime
