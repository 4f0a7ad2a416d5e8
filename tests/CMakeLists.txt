# tests/: GoogleTest suites mirroring the component tree. Tests that need real volumes read them
# from $IBVR_DATA (.ci/run sets it); GL tests run headless on EGL (label `gl`).
set(IBVR_TEST_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

function(ibvr_add_test_suite name dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs} ${CMAKE_CURRENT_SOURCE_DIR}/common/test_util.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE
    IBVR_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    IBVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    IBVR_BINARY_DIR="${PROJECT_BINARY_DIR}")
  ibvr_set_warnings(${name})
  set(labels ${dir})
  if(dir STREQUAL "runtime" OR dir STREQUAL "runtime_alloc")
    list(APPEND labels gl)  # needs EGL (Mesa llvmpipe, surfaceless platform)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
    ENVIRONMENT "IBVR_BINARY_DIR=${PROJECT_BINARY_DIR}")
  # Labels are set by a script that ctest includes after the discovered tests: passed through
  # gtest_discover_tests(PROPERTIES), a list such as "runtime;gl" is split into separate arguments
  # and `gl` becomes a property name, so `ctest -L gl` found nothing.
  set(label_script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${label_script}
    "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_script})
endfunction()

ibvr_add_test_suite(ibvr_formats_tests formats ibvr_formats ibvr_rayslices ibvr_formats_testing)
if(TARGET ibvr_baker)
  ibvr_add_test_suite(ibvr_baker_tests baker ibvr_baker glm::glm nlohmann_json::nlohmann_json hwy::hwy)
  # test_raycast_simd.cpp checks the ray caster's private SIMD kernel against its scalar one.
  target_include_directories(ibvr_baker_tests PRIVATE ${PROJECT_SOURCE_DIR}/baker/src)
endif()
if(TARGET ibvr_runtime)
  ibvr_add_test_suite(ibvr_runtime_tests runtime ibvr_runtime ibvr_formats ibvr_formats_writer ibvr_host_support)
  # Its own executable: it replaces the global operator new to count what bypasses the host's allocator.
  ibvr_add_test_suite(ibvr_runtime_alloc_tests runtime_alloc ibvr_runtime ibvr_formats ibvr_formats_writer
    ibvr_host_support)
endif()
if(IBVR_BUILD_SAMPLES)
  ibvr_add_test_suite(ibvr_samples_tests samples ibvr_orbit_camera)
endif()
if(TARGET ibvr_baker)
  ibvr_add_test_suite(ibvr_cli_tests cli ibvr_baker)
  get_property(has_mpi GLOBAL PROPERTY IBVR_BAKE_HAS_MPI)
  if(has_mpi)
    target_compile_definitions(ibvr_cli_tests PRIVATE IBVR_TEST_BAKE_HAS_MPI=1)
  endif()
endif()
