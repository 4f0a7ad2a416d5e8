# runtime/: the embeddable renderer. Depends on zstd (through ibvr::formats) and OpenGL ES 3 only.
file(GLOB IBVR_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(IBVR_SHARED)
  # Only the ibvr_ C API leaves the library: hidden visibility for its own code, and a version
  # script for everything linked into it (ibvr_formats). The soname carries major.minor while the
  # major version is 0 (minor versions may break the ABI until 1.0).
  add_library(ibvr_runtime SHARED ${IBVR_RUNTIME_SOURCES})
  set(IBVR_SOVERSION ${PROJECT_VERSION_MAJOR})
  if(PROJECT_VERSION_MAJOR EQUAL 0)
    set(IBVR_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  endif()
  set_target_properties(ibvr_runtime PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    VERSION ${PROJECT_VERSION} SOVERSION ${IBVR_SOVERSION})
  target_compile_definitions(ibvr_runtime PRIVATE IBVR_SHARED_BUILD=1)
  target_link_options(ibvr_runtime PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/ibvr_runtime.map"
    "LINKER:--no-undefined")
  set_property(TARGET ibvr_formats PROPERTY POSITION_INDEPENDENT_CODE ON)
else()
  add_library(ibvr_runtime ${IBVR_RUNTIME_SOURCES})
endif()
add_library(ibvr::runtime ALIAS ibvr_runtime)
target_include_directories(ibvr_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_link_libraries(ibvr_runtime PRIVATE ibvr_formats PkgConfig::GLES Threads::Threads)
target_compile_definitions(ibvr_runtime PRIVATE IBVR_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(ibvr_runtime PROPERTIES EXPORT_NAME runtime)
ibvr_set_warnings(ibvr_runtime)
