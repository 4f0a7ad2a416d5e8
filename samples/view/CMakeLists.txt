# samples/view: ibvr-view, the GLFW viewer (Dear ImGui for the stats overlay and the clip-plane panel,
# from Debian's libimgui-dev).
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
add_executable(ibvr-view main.cpp orbit_camera.cpp view_input.cpp view_overlay.cpp view_panels.cpp view_recut.cpp)
target_link_libraries(ibvr-view PRIVATE ibvr_runtime ibvr_formats ibvr_rayslices glfw PkgConfig::IMGUI
  PkgConfig::GLES CLI11::CLI11 ibvr_cli_support glm::glm ${CMAKE_DL_LIBS})
target_include_directories(ibvr-view PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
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
