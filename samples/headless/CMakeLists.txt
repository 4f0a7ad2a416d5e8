# samples/headless: the plain C host without a window (EGL, a framebuffer object, one key view to a
# PPM). Builds inside the ibvr tree and, unchanged, against an installed ibvr:
#   cmake -S samples/headless -B build-headless -DCMAKE_PREFIX_PATH=/path/to/prefix
# or with no build system at all: cc headless.c $(pkg-config --cflags --libs ibvr-runtime) -lEGL
cmake_minimum_required(VERSION 3.16)
project(ibvr_headless_sample C)
if(NOT TARGET ibvr::runtime)
  find_package(ibvr REQUIRED)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(HEADLESS_EGL REQUIRED IMPORTED_TARGET egl glesv2)
add_executable(ibvr-headless headless.c)
target_link_libraries(ibvr-headless PRIVATE ibvr::runtime PkgConfig::HEADLESS_EGL)
