// tests/runtime/test_gl_messages.cpp: how the runtime's messages spell GL values (gl_api.h): every
// GL error as "GL error 0x" and at least 4 hex digits, in create's messages as in draw's.
#include "../../runtime/src/gl_api.h"

#include <gtest/gtest.h>

using namespace ibvr::runtime;

namespace {

TEST(GlMessages, ErrorsInHex) {
    EXPECT_EQ(glErrorMessage(GL_INVALID_ENUM), "GL error 0x0500");
    EXPECT_EQ(glErrorMessage(GL_INVALID_OPERATION), "GL error 0x0502");
    EXPECT_EQ(glErrorMessage(GL_OUT_OF_MEMORY), "GL error 0x0505");
    EXPECT_EQ(glErrorMessage(GL_INVALID_FRAMEBUFFER_OPERATION), "GL error 0x0506");
    EXPECT_EQ(glHex(GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT), "0x8cd6");
    EXPECT_EQ(glHex(0x12345u), "0x12345");
}

}  // namespace
