# samples/render: ibvr-render, the headless renderer (EGL, surfaceless) of ../shared/CONTRACT.md.
# --views SPEC builds the same cameras as the baker (ibvr::baker's makeViewSet) from the volume box
# recorded in the asset's metadata; without the baker, --views accepts a JSON camera file only.
add_executable(ibvr-render main.cpp)
target_link_libraries(ibvr-render PRIVATE ibvr_runtime ibvr_formats ibvr_rayslices PkgConfig::EGL PkgConfig::GLES
  CLI11::CLI11 nlohmann_json::nlohmann_json)
if(IBVR_BUILD_BAKER)
  target_link_libraries(ibvr-render PRIVATE ibvr_baker)
  target_compile_definitions(ibvr-render PRIVATE IBVR_RENDER_HAVE_BAKER=1)
endif()
target_include_directories(ibvr-render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
ibvr_set_warnings(ibvr-render)
install(TARGETS ibvr-render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
