# samples/render: ibvr-render, the headless renderer (EGL, surfaceless) of the command-line contract
# (docs/cli.md). --views SPEC builds the same cameras as the baker (formats/view_set.h) from the volume
# box recorded in the asset's metadata; it links no baker code.
add_executable(ibvr-render main.cpp)
target_link_libraries(ibvr-render PRIVATE ibvr_runtime ibvr_formats ibvr_rayslices ibvr_cli_support
  ibvr_host_support CLI11::CLI11)
ibvr_set_warnings(ibvr-render)
install(TARGETS ibvr-render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
