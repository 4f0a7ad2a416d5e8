# samples/common: what the command-line programs (ibvr-bake, ibvr-render, ibvr-view) share. The
# top-level CMakeLists adds it before baker/ and samples/.
add_library(ibvr_cli_support STATIC camera_options.cpp)
target_include_directories(ibvr_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ibvr_cli_support PUBLIC ibvr_rayslices CLI11::CLI11)
ibvr_set_warnings(ibvr_cli_support)
