// runtime/src/gl_api.h: the OpenGL ES 3.0 functions the runtime calls, loaded once per renderer
// through the host's get_proc_address (or taken from the linked libGLESv2 when it is NULL), so the
// runtime works with any loader and never depends on a global GL dispatch.
#pragma once

#include <GLES3/gl3.h>

#include <string>

namespace ibvr::runtime {

#define IBVR_GL_FUNCTIONS(X)                                       \
    X(PFNGLACTIVETEXTUREPROC, glActiveTexture)                     \
    X(PFNGLATTACHSHADERPROC, glAttachShader)                       \
    X(PFNGLBINDATTRIBLOCATIONPROC, glBindAttribLocation)           \
    X(PFNGLBINDBUFFERPROC, glBindBuffer)                           \
    X(PFNGLBINDFRAMEBUFFERPROC, glBindFramebuffer)                 \
    X(PFNGLBINDSAMPLERPROC, glBindSampler)                         \
    X(PFNGLBINDTEXTUREPROC, glBindTexture)                         \
    X(PFNGLBINDVERTEXARRAYPROC, glBindVertexArray)                 \
    X(PFNGLBLENDEQUATIONSEPARATEPROC, glBlendEquationSeparate)     \
    X(PFNGLBLENDFUNCSEPARATEPROC, glBlendFuncSeparate)             \
    X(PFNGLBUFFERDATAPROC, glBufferData)                           \
    X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, glCheckFramebufferStatus)   \
    X(PFNGLCLEARPROC, glClear)                                     \
    X(PFNGLCLEARCOLORPROC, glClearColor)                           \
    X(PFNGLCLEARDEPTHFPROC, glClearDepthf)                         \
    X(PFNGLCOLORMASKPROC, glColorMask)                             \
    X(PFNGLCOMPILESHADERPROC, glCompileShader)                     \
    X(PFNGLCOPYTEXSUBIMAGE3DPROC, glCopyTexSubImage3D)             \
    X(PFNGLCREATEPROGRAMPROC, glCreateProgram)                     \
    X(PFNGLCREATESHADERPROC, glCreateShader)                       \
    X(PFNGLDELETEBUFFERSPROC, glDeleteBuffers)                     \
    X(PFNGLDELETEFRAMEBUFFERSPROC, glDeleteFramebuffers)           \
    X(PFNGLDELETEPROGRAMPROC, glDeleteProgram)                     \
    X(PFNGLDELETESHADERPROC, glDeleteShader)                       \
    X(PFNGLDELETETEXTURESPROC, glDeleteTextures)                   \
    X(PFNGLDELETEVERTEXARRAYSPROC, glDeleteVertexArrays)           \
    X(PFNGLDEPTHFUNCPROC, glDepthFunc)                             \
    X(PFNGLDEPTHMASKPROC, glDepthMask)                             \
    X(PFNGLDISABLEPROC, glDisable)                                 \
    X(PFNGLDRAWARRAYSPROC, glDrawArrays)                           \
    X(PFNGLENABLEPROC, glEnable)                                   \
    X(PFNGLENABLEVERTEXATTRIBARRAYPROC, glEnableVertexAttribArray) \
    X(PFNGLFRAMEBUFFERTEXTURE2DPROC, glFramebufferTexture2D)       \
    X(PFNGLFRAMEBUFFERTEXTURELAYERPROC, glFramebufferTextureLayer) \
    X(PFNGLGENBUFFERSPROC, glGenBuffers)                           \
    X(PFNGLGENFRAMEBUFFERSPROC, glGenFramebuffers)                 \
    X(PFNGLGENTEXTURESPROC, glGenTextures)                         \
    X(PFNGLGENVERTEXARRAYSPROC, glGenVertexArrays)                 \
    X(PFNGLGETBOOLEANVPROC, glGetBooleanv)                         \
    X(PFNGLGETERRORPROC, glGetError)                               \
    X(PFNGLGETFLOATVPROC, glGetFloatv)                             \
    X(PFNGLGETINTEGERVPROC, glGetIntegerv)                         \
    X(PFNGLGETPROGRAMINFOLOGPROC, glGetProgramInfoLog)             \
    X(PFNGLGETPROGRAMIVPROC, glGetProgramiv)                       \
    X(PFNGLGETSHADERINFOLOGPROC, glGetShaderInfoLog)               \
    X(PFNGLGETSHADERIVPROC, glGetShaderiv)                         \
    X(PFNGLGETSTRINGPROC, glGetString)                             \
    X(PFNGLGETUNIFORMLOCATIONPROC, glGetUniformLocation)           \
    X(PFNGLISENABLEDPROC, glIsEnabled)                             \
    X(PFNGLLINKPROGRAMPROC, glLinkProgram)                         \
    X(PFNGLPIXELSTOREIPROC, glPixelStorei)                         \
    X(PFNGLSHADERSOURCEPROC, glShaderSource)                       \
    X(PFNGLTEXIMAGE2DPROC, glTexImage2D)                           \
    X(PFNGLTEXIMAGE3DPROC, glTexImage3D)                           \
    X(PFNGLTEXPARAMETERIPROC, glTexParameteri)                     \
    X(PFNGLTEXSUBIMAGE2DPROC, glTexSubImage2D)                     \
    X(PFNGLTEXSUBIMAGE3DPROC, glTexSubImage3D)                     \
    X(PFNGLUNIFORM1FPROC, glUniform1f)                             \
    X(PFNGLUNIFORM1IPROC, glUniform1i)                             \
    X(PFNGLUNIFORM2IPROC, glUniform2i)                             \
    X(PFNGLUNIFORM4FPROC, glUniform4f)                             \
    X(PFNGLUNIFORMMATRIX4FVPROC, glUniformMatrix4fv)               \
    X(PFNGLUSEPROGRAMPROC, glUseProgram)                           \
    X(PFNGLVERTEXATTRIBIPOINTERPROC, glVertexAttribIPointer)       \
    X(PFNGLVERTEXATTRIBPOINTERPROC, glVertexAttribPointer)         \
    X(PFNGLVIEWPORTPROC, glViewport)

struct GlApi {
#define IBVR_GL_DECLARE(type, name) type name = nullptr;
    IBVR_GL_FUNCTIONS(IBVR_GL_DECLARE)
#undef IBVR_GL_DECLARE
};

using GetProcAddress = void (*(*)(const char*))(void);

// Fills `api`; on failure returns false and names the first missing function in *missing.
bool loadGlApi(GetProcAddress get_proc_address, GlApi* api, std::string* missing);

// A GL enum as messages show it: "0x" and at least 4 hex digits ("0x0505").
std::string glHex(GLenum value);
// A glGetError result as messages show it: "GL error 0x0505". The one spelling for every message.
std::string glErrorMessage(GLenum error);

// Sampling of a texture the runtime owns, bound to `target`: `filter` both ways, edges clamped, one
// mip level.
void setTextureSampling(const GlApi& gl, GLenum target, GLint filter);

}  // namespace ibvr::runtime
