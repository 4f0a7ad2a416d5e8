# samples/view: ibvr-view, the GLFW viewer (Dear ImGui for the stats overlay and the clip-plane panel,
# from Debian's libimgui-dev).
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
# The orbit camera is a library of its own so that tests/samples checks it through its header.
add_library(ibvr_orbit_camera STATIC orbit/orbit_camera.cpp)
target_include_directories(ibvr_orbit_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/orbit)
target_link_libraries(ibvr_orbit_camera PUBLIC ibvr_formats glm::glm)
ibvr_set_warnings(ibvr_orbit_camera)
add_executable(ibvr-view main.cpp view_input.cpp view_overlay.cpp view_panels.cpp view_recut.cpp)
target_link_libraries(ibvr-view PRIVATE ibvr_orbit_camera)
target_link_libraries(ibvr-view PRIVATE ibvr_runtime ibvr_formats ibvr_rayslices glfw PkgConfig::IMGUI
  PkgConfig::GLES CLI11::CLI11 ibvr_cli_support glm::glm ${CMAKE_DL_LIBS})
target_link_libraries(ibvr-view PRIVATE ibvr_host_support)
# Re-cutting editable assets runs the baker's recut (recut.h) on a worker thread; without the baker
# the viewer still builds and its clip panel says why re-cutting is off.
if(TARGET ibvr_baker)
  target_link_libraries(ibvr-view PRIVATE ibvr_baker)
  target_compile_definitions(ibvr-view PRIVATE IBVR_VIEW_RECUT=1)
else()
  target_compile_definitions(ibvr-view PRIVATE IBVR_VIEW_RECUT=0)
endif()
ibvr_set_warnings(ibvr-view)
install(TARGETS ibvr-view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
