# runtime/: the embeddable renderer. Depends on zstd (through ibvr::formats) and OpenGL ES 3 only.
file(GLOB IBVR_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ibvr_runtime ${IBVR_RUNTIME_SOURCES})
add_library(ibvr::runtime ALIAS ibvr_runtime)
target_include_directories(ibvr_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_link_libraries(ibvr_runtime PRIVATE ibvr_formats PkgConfig::GLES)
target_compile_definitions(ibvr_runtime PRIVATE IBVR_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(ibvr_runtime PROPERTIES EXPORT_NAME runtime)
ibvr_set_warnings(ibvr_runtime)
