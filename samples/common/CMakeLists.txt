# samples/common: what the programs around the runtime share. The top-level CMakeLists adds it before
# baker/, samples/, tests/ and bench/.
# ibvr_cli_support   the camera options of every command line (ibvr-bake, ibvr-render, ibvr-view)
# ibvr_host_support  host-side helpers: a headless EGL context and an offscreen framebuffer
#                    (headless_egl.h), ibvr_camera conversions (camera_convert.h), the leak-check
#                    workaround for GL drivers (keep_libraries_mapped.h); what ibvr-render and
#                    ibvr-view use, and what tests and benchmarks use to stand in for a host
if(IBVR_BUILD_BAKER OR IBVR_BUILD_SAMPLES)
  add_library(ibvr_cli_support STATIC camera_options.cpp)
  target_include_directories(ibvr_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(ibvr_cli_support PUBLIC ibvr_rayslices CLI11::CLI11)
  ibvr_set_warnings(ibvr_cli_support)
endif()
if(TARGET ibvr_runtime)
  add_library(ibvr_host_support INTERFACE)
  target_include_directories(ibvr_host_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(ibvr_host_support INTERFACE ibvr_runtime ibvr_formats PkgConfig::EGL PkgConfig::GLES)
endif()
