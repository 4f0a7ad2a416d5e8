# formats/: the one place that knows the bytes of the .olf asset and of the ray-slice set.
# ibvr::formats         the asset reader (zstd only): all the runtime links; no writer, no global state
# ibvr::formats_writer  the asset writer and the crash-safe file write (atomic replacement, halt on
#                       interruption, clean-up of dead writers' temporaries): the tools' side
# ibvr::rayslices       ray-slice sets, PNG, camera JSON and the other interchange files of the bake
#                       (libpng, libdeflate, nlohmann_json)
add_library(ibvr_formats src/asset_reader.cpp src/asset_sections.cpp src/asset_layout.cpp src/bytes.cpp)
add_library(ibvr::formats ALIAS ibvr_formats)
target_include_directories(ibvr_formats PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE src)
target_link_libraries(ibvr_formats PUBLIC $<BUILD_INTERFACE:glm::glm> PRIVATE zstd::libzstd_shared)
set_target_properties(ibvr_formats PROPERTIES EXPORT_NAME formats)
ibvr_set_warnings(ibvr_formats)

add_library(ibvr_formats_writer src/asset_writer.cpp src/file_write.cpp)
add_library(ibvr::formats_writer ALIAS ibvr_formats_writer)
target_include_directories(ibvr_formats_writer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> PRIVATE src)
target_link_libraries(ibvr_formats_writer PUBLIC ibvr_formats PRIVATE zstd::libzstd_shared Threads::Threads)
ibvr_set_warnings(ibvr_formats_writer)

if(IBVR_BUILD_BAKER OR IBVR_BUILD_SAMPLES OR IBVR_BUILD_TESTS OR IBVR_BUILD_FUZZERS)
  # A fuzz-only build (baker, samples and tests off) has not looked for these yet; GLOBAL so the
  # fuzz targets in fuzz/ can link what ibvr_rayslices links.
  if(NOT TARGET PNG::PNG)
    find_package(PNG REQUIRED GLOBAL)
  endif()
  if(NOT TARGET nlohmann_json::nlohmann_json)
    find_package(nlohmann_json 3.10 CONFIG REQUIRED GLOBAL)
  endif()
  # libdeflate: the fast PNG decode path of png_io.cpp (libpng's zlib inflate is several times slower).
  if(NOT TARGET PkgConfig::LIBDEFLATE)
    find_package(PkgConfig REQUIRED)
    pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET GLOBAL libdeflate)
  endif()
  add_library(ibvr_rayslices src/rayslices.cpp src/png_io.cpp src/camera_json.cpp src/depth_png.cpp
    src/editable.cpp src/progress_record.cpp src/asset_metadata.cpp src/view_set.cpp src/text_parse.cpp)
  add_library(ibvr::rayslices ALIAS ibvr_rayslices)
  target_include_directories(ibvr_rayslices PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> PRIVATE src)
  target_link_libraries(ibvr_rayslices PUBLIC ibvr_formats_writer PRIVATE PNG::PNG PkgConfig::LIBDEFLATE nlohmann_json::nlohmann_json)
  ibvr_set_warnings(ibvr_rayslices)
endif()

# ibvr::formats_testing: what the tests, benchmarks and fuzz targets use of formats beyond its
# public API, as headers of their own: the golden asset's content and the fuzz targets' bodies
# (formats/testing/include/ibvr/formats/testing/). They use only public headers of formats.
if(IBVR_BUILD_TESTS OR IBVR_BUILD_FUZZERS)
  add_library(ibvr_formats_testing INTERFACE)
  add_library(ibvr::formats_testing ALIAS ibvr_formats_testing)
  target_include_directories(ibvr_formats_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/testing/include)
  target_link_libraries(ibvr_formats_testing INTERFACE ibvr_rayslices zstd::libzstd_shared)
endif()

# The golden asset's generator (formats/golden/regenerate.sh runs it).
if(IBVR_BUILD_TESTS)
  add_executable(ibvr_make_golden golden/make_golden.cpp)
  target_link_libraries(ibvr_make_golden PRIVATE ibvr_formats_writer ibvr_formats_testing zstd::libzstd_shared)
  ibvr_set_warnings(ibvr_make_golden)
endif()
