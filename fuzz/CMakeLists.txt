# fuzz/: libFuzzer targets (clang). Each target's seed corpus under tests/corpus/ also replays as an
# ordinary test (see tests/), so the corpus keeps guarding against regressions without clang.
# The top-level CMakeLists instruments every library with -fsanitize=fuzzer-no-link when fuzzers are
# on, so coverage reaches our readers, not only the entry points.
#   formats targets: fuzz_asset, fuzz_views_json, fuzz_png (ibvr_formats + ibvr_rayslices)
#   baker targets:   fuzz_volume_header, fuzz_tf, fuzz_mesh, fuzz_part, fuzz_zarr, fuzz_vti, fuzz_dicom (the baker's readers)
# A fuzz-only build (-DIBVR_BUILD_BAKER=OFF, as scripts/test.sh configures it) does not need CGAL:
# the baker targets then link ibvr_fuzz_readers, just the reader sources, instead of ibvr_baker.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "IBVR_BUILD_FUZZERS needs clang (CC=clang CXX=clang++)")
endif()
set(IBVR_BAKER_FUZZERS fuzz_mesh fuzz_volume_header fuzz_tf fuzz_part fuzz_zarr fuzz_vti fuzz_dicom)
if(TARGET ibvr_baker)
  set(IBVR_FUZZ_BAKER_LIB ibvr_baker)
else()
  if(NOT TARGET ZLIB::ZLIB)
    find_package(ZLIB REQUIRED)
  endif()
  set(src ${PROJECT_SOURCE_DIR}/baker/src)
  add_library(ibvr_fuzz_readers STATIC
    ${src}/volume/volume.cpp ${src}/volume/volume_decode.cpp ${src}/volume/nrrd_read.cpp
    ${src}/volume/metaimage_read.cpp ${src}/volume/nifti_read.cpp ${src}/volume/raw_read.cpp
    ${src}/volume/volume_source.cpp ${src}/volume/volume_layout.cpp ${src}/volume/grid_volume.cpp
    ${src}/volume/zarr_read.cpp ${src}/volume/zarr_parse.cpp
    ${src}/volume/vti_read.cpp ${src}/volume/vti_decode.cpp
    ${src}/volume/dicom_read.cpp ${src}/volume/dicom_structure.cpp ${src}/volume/dicom_isolate.cpp
    ${src}/volume/dicom_series.cpp ${src}/volume/dicom_module.cpp
    ${PROJECT_SOURCE_DIR}/baker/dicom/dicom_gdcm.cpp ${PROJECT_SOURCE_DIR}/baker/dicom/dicom_headers.cpp
    ${src}/common/scratch.cpp
    ${src}/tf/transfer_function.cpp ${src}/mesh/mesh_io.cpp ${src}/mesh/mesh.cpp
    ${src}/bake/part.cpp ${src}/bake/depth_from_views.cpp ${src}/common/metadata_json.cpp)
  target_include_directories(ibvr_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR}/baker/include PRIVATE ${src})
  target_link_libraries(ibvr_fuzz_readers PUBLIC ibvr_rayslices ibvr_formats ibvr_formats_writer
    PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json zstd::libzstd_shared Threads::Threads)
  pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)  # OME-Zarr chunks (zarr_parse.cpp)
  target_link_libraries(ibvr_fuzz_readers PRIVATE PkgConfig::BLOSC)
  find_package(EXPAT REQUIRED)
  if(NOT TARGET PkgConfig::LZ4)
    pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
  endif()
  target_link_libraries(ibvr_fuzz_readers PRIVATE EXPAT::EXPAT PkgConfig::LZ4)
  find_package(GDCM REQUIRED CONFIG)  # the DICOM reader, its GDCM part compiled in (dicom_gdcm.h)
  target_link_libraries(ibvr_fuzz_readers PRIVATE gdcmMSFF)
  target_compile_definitions(ibvr_fuzz_readers PRIVATE IBVR_DICOM_LINKED=1 IBVR_VERSION_STRING="${PROJECT_VERSION}")
  ibvr_set_warnings(ibvr_fuzz_readers)
  set(IBVR_FUZZ_BAKER_LIB ibvr_fuzz_readers)
endif()
file(GLOB IBVR_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${IBVR_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  if(name IN_LIST IBVR_BAKER_FUZZERS)
    target_link_libraries(${name} PRIVATE ${IBVR_FUZZ_BAKER_LIB})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/baker/src)  # fuzz_zarr: volume/zarr_read.h
  else()
    target_link_libraries(${name} PRIVATE ibvr_formats ibvr_rayslices ibvr_formats_testing)
  endif()
endforeach()
# fuzz_dicom calls the DICOM reader's private entry point (volume/dicom_read.h).
target_include_directories(fuzz_dicom PRIVATE ${PROJECT_SOURCE_DIR}/baker/src)
# volume/zarr_read.h declares its JSON helpers over nlohmann::json (json_fwd.hpp).
target_link_libraries(fuzz_zarr PRIVATE nlohmann_json::nlohmann_json)
