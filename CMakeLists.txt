# ibvr: image-based volume rendering with opacity light fields.
# Top-level build: options, dependencies (all from Debian packages via find_package/pkg-config),
# the component subdirectories, and the install/export of ibvr::formats and ibvr::runtime.
cmake_minimum_required(VERSION 3.25)
project(ibvr VERSION 0.1.0 LANGUAGES C CXX)

option(IBVR_BUILD_BAKER "Build the baker library and ibvr-bake" ON)
option(IBVR_BUILD_RUNTIME "Build the OpenGL ES runtime" ON)
option(IBVR_BUILD_SAMPLES "Build ibvr-render, ibvr-view and the embedding samples" ON)
option(IBVR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(IBVR_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(IBVR_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(IBVR_WERROR "Treat warnings as errors" OFF)
option(IBVR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(IBVR_SHARED "Build ibvr_runtime as a shared library (versioned soname) exporting only the ibvr_ C API" OFF)
if(IBVR_SHARED AND (IBVR_BUILD_TESTS OR IBVR_BUILD_BENCH))
  message(FATAL_ERROR "IBVR_SHARED: the tests and benchmarks reach into the runtime's internals, which the "
                      "shared library hides; configure with -DIBVR_BUILD_TESTS=OFF -DIBVR_BUILD_BENCH=OFF")
endif()
# `mpirun -np N ibvr-bake bake ...` (docs/distributed.md). AUTO: with MPI when the build finds it.
set(IBVR_WITH_MPI AUTO CACHE STRING "Build ibvr-bake with MPI: ON, OFF or AUTO")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/IbvrWarnings.cmake)

if(IBVR_BUILD_FUZZERS)
  # Coverage instrumentation for every library the fuzz targets link (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(IBVR_SANITIZE)
  # -O1 and line tables only keep the sanitizer build and its run short (scripts/test.sh); reports
  # still name file:line. Frame pointers keep LeakSanitizer's stacks whole.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
    -O1 $<IF:$<CXX_COMPILER_ID:Clang>,-gline-tables-only,-g1>)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- Dependencies -------------------------------------------------------------------------------
find_package(PkgConfig REQUIRED)
find_package(zstd CONFIG REQUIRED)
find_package(Threads REQUIRED)
if(IBVR_BUILD_BAKER OR IBVR_BUILD_SAMPLES OR IBVR_BUILD_TESTS)
  find_package(PNG REQUIRED)
  find_package(ZLIB REQUIRED)
  find_package(nlohmann_json 3.10 CONFIG REQUIRED)
  find_package(CLI11 CONFIG REQUIRED)
endif()
# Header-only: the camera convention (formats/camera_model.h) and all vector math use it.
find_package(glm CONFIG REQUIRED)
if(IBVR_BUILD_BAKER)
  find_package(CGAL CONFIG REQUIRED)
  # Google Highway (libhwy-dev): the ray caster's SIMD kernel, dispatched at run time.
  find_package(hwy CONFIG REQUIRED)
endif()
if(IBVR_BUILD_RUNTIME OR IBVR_BUILD_SAMPLES)
  pkg_check_modules(GLES REQUIRED IMPORTED_TARGET glesv2)
  pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
endif()
if(IBVR_BUILD_SAMPLES)
  find_package(glfw3 3.3 CONFIG REQUIRED)
endif()
if(IBVR_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()
if(IBVR_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
endif()

# ---- Components ---------------------------------------------------------------------------------
add_subdirectory(formats)
if(IBVR_BUILD_RUNTIME)
  add_subdirectory(runtime)
endif()
if(IBVR_BUILD_BAKER OR IBVR_BUILD_SAMPLES OR IBVR_BUILD_TESTS OR IBVR_BUILD_BENCH)
  # The command lines' shared options (ibvr-bake uses them too) and the host-side helpers that the
  # samples, tests and benchmarks share.
  add_subdirectory(samples/common)
endif()
if(IBVR_BUILD_BAKER)
  add_subdirectory(baker)
endif()
if(IBVR_BUILD_SAMPLES)
  add_subdirectory(samples)
endif()
if(IBVR_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(IBVR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(IBVR_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---- Install / export ---------------------------------------------------------------------------
include(CMakePackageConfigHelpers)
# ibvr_formats is installed (and exported) for the static runtime, which links it; the shared
# runtime carries it inside.
set(IBVR_INSTALL_TARGETS)
if(NOT IBVR_SHARED OR NOT TARGET ibvr_runtime)
  list(APPEND IBVR_INSTALL_TARGETS ibvr_formats)
endif()
if(TARGET ibvr_runtime)
  list(APPEND IBVR_INSTALL_TARGETS ibvr_runtime)
endif()
install(TARGETS ${IBVR_INSTALL_TARGETS} EXPORT ibvrTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Public: ibvr::runtime and its two headers, ibvr/ibvr.h (C) and ibvr/ibvr.hpp (C++ wrapper).
# libibvr_formats.a is installed and exported only because the static runtime links it; its headers
# are the repository's own and are not installed (docs/embedding.md).
if(TARGET ibvr_runtime)
  install(DIRECTORY runtime/include/ibvr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()
install(EXPORT ibvrTargets NAMESPACE ibvr:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ibvr)
configure_package_config_file(cmake/ibvrConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ibvrConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ibvr)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ibvrConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ibvrConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ibvrConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ibvr)
if(TARGET ibvr_runtime)
  # The prefix as seen from the installed .pc file (LIBDIR/pkgconfig), e.g. "../..".
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
    message(FATAL_ERROR "ibvr-runtime.pc: CMAKE_INSTALL_LIBDIR must be relative to the prefix")
  endif()
  # Static: a host links everything the libraries need (C++ runtime, zstd, GLESv2); shared: only
  # the library, which carries its own dependencies.
  if(IBVR_SHARED)
    # GLESv2 stays public: every host of a GL renderer calls GL itself (samples/headless does).
    set(IBVR_PC_REQUIRES "Requires: glesv2\nRequires.private: libzstd")
    set(IBVR_PC_LIBS "-L\${libdir} -libvr_runtime")
  else()
    set(IBVR_PC_REQUIRES "Requires: libzstd glesv2")
    set(IBVR_PC_LIBS "-L\${libdir} -libvr_runtime -libvr_formats -lstdc++ -lm -lpthread")
  endif()
  file(RELATIVE_PATH IBVR_PC_PREFIX_FROM_PCDIR "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
  string(REGEX REPLACE "/$" "" IBVR_PC_PREFIX_FROM_PCDIR "${IBVR_PC_PREFIX_FROM_PCDIR}")
  configure_file(cmake/ibvr-runtime.pc.in ${CMAKE_CURRENT_BINARY_DIR}/ibvr-runtime.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ibvr-runtime.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
