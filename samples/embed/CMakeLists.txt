# samples/embed: the minimal C host app. Builds inside the ibvr tree and, unchanged, against an
# installed ibvr:  cmake -S samples/embed -B build-embed -DCMAKE_PREFIX_PATH=/path/to/prefix
cmake_minimum_required(VERSION 3.16)
project(ibvr_embed_sample C CXX)
if(NOT TARGET ibvr::runtime)
  find_package(ibvr REQUIRED)
endif()
find_package(glfw3 3.3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EMBED_GLES REQUIRED IMPORTED_TARGET glesv2)
add_executable(ibvr-embed embed.c)
target_link_libraries(ibvr-embed PRIVATE ibvr::runtime glfw PkgConfig::EMBED_GLES m)
