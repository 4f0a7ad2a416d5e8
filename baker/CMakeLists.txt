# baker/: the offline bake (volume input, transfer functions, view sets, ray caster, proxy, key
# views, packing) as a library, plus the thin ibvr-bake CLI.
# One folder per subsystem under src/ (volume, tf, raycast, mesh, proxy, slices, keyviews, pack,
# recut, bake, common).
file(GLOB_RECURSE IBVR_BAKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ibvr_baker ${IBVR_BAKER_SOURCES})
add_library(ibvr::baker ALIAS ibvr_baker)
target_include_directories(ibvr_baker PUBLIC include PRIVATE src)
target_link_libraries(ibvr_baker
  PUBLIC ibvr_formats ibvr_rayslices Threads::Threads
  PRIVATE glm::glm nlohmann_json::nlohmann_json ZLIB::ZLIB CGAL::CGAL zstd::libzstd_shared hwy::hwy)
# The ray caster's scalar and SIMD kernels must round alike on every CPU (raycast_simd.h): no
# contraction of a * b + c into fused multiply-adds, which only some targets would do.
set_source_files_properties(src/raycast/raycast.cpp src/raycast/raycast_walk.cpp src/raycast/raycast_simd.cpp
  src/raycast/raycast_bricks.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_compile_definitions(ibvr_baker PRIVATE IBVR_VERSION_STRING="${PROJECT_VERSION}"
  CGAL_DISABLE_GMP=0)
ibvr_set_warnings(ibvr_baker)
# OME-Zarr chunks compressed with Blosc (zarr_parse.cpp); Debian's libblosc-dev ships blosc.pc.
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
target_link_libraries(ibvr_baker PRIVATE PkgConfig::BLOSC)
# The .vti reader (src/volume/vti_read.cpp, vti_decode.cpp): expat for the XML, lz4 for vtkLZ4DataCompressor
# blocks.
find_package(EXPAT REQUIRED)
if(NOT TARGET PkgConfig::LZ4)
  pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
endif()
target_link_libraries(ibvr_baker PRIVATE EXPAT::EXPAT PkgConfig::LZ4)
# DICOM series (src/volume/dicom_*.cpp) through GDCM (Debian libgdcm-dev). The part that calls GDCM
# (dicom/) is a module, loaded the first time a DICOM input is read (src/volume/dicom_gdcm.h): GDCM
# builds its dictionaries when its libraries load, about 28 ms before main() that every run paid.
# It lands in lib/ibvr/ of the build tree (beside baker/, tests/, bench/) and of the install tree.
find_package(GDCM REQUIRED CONFIG)
add_library(ibvr_dicom MODULE dicom/dicom_gdcm.cpp dicom/dicom_headers.cpp)
target_include_directories(ibvr_dicom PRIVATE src include)
target_link_libraries(ibvr_dicom PRIVATE gdcmMSFF ibvr_rayslices ibvr_formats)
target_compile_definitions(ibvr_dicom PRIVATE IBVR_VERSION_STRING="${PROJECT_VERSION}")
# Only ibvr_dicom_gdcm is exported; the static libraries' symbols stay inside.
set_target_properties(ibvr_dicom PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/ibvr)
target_link_options(ibvr_dicom PRIVATE -Wl,--exclude-libs,ALL)
ibvr_set_warnings(ibvr_dicom)
add_dependencies(ibvr_baker ibvr_dicom)
target_link_libraries(ibvr_baker PRIVATE ${CMAKE_DL_LIBS})
file(RELATIVE_PATH IBVR_DICOM_INSTALL_RELDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/ibvr)
set_source_files_properties(src/volume/dicom_module.cpp PROPERTIES
  COMPILE_DEFINITIONS IBVR_DICOM_INSTALL_RELDIR="${IBVR_DICOM_INSTALL_RELDIR}")
install(TARGETS ibvr_dicom LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/ibvr)

file(GLOB IBVR_BAKE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(ibvr-bake ${IBVR_BAKE_CLI_SOURCES})
target_link_libraries(ibvr-bake PRIVATE ibvr_baker ibvr_cli_support CLI11::CLI11 nlohmann_json::nlohmann_json glm::glm)
target_compile_definitions(ibvr-bake PRIVATE IBVR_VERSION_STRING="${PROJECT_VERSION}")
ibvr_set_warnings(ibvr-bake)
if(NOT IBVR_WITH_MPI STREQUAL "OFF")
  if(IBVR_WITH_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI QUIET COMPONENTS CXX)
  endif()
  if(MPI_CXX_FOUND)
    target_link_libraries(ibvr-bake PRIVATE MPI::MPI_CXX)
    target_compile_definitions(ibvr-bake PRIVATE IBVR_HAVE_MPI=1)
  endif()
endif()
message(STATUS "ibvr-bake with MPI: ${MPI_CXX_FOUND}")
# tests/ runs the mpirun tests only when ibvr-bake has MPI.
set_property(GLOBAL PROPERTY IBVR_BAKE_HAS_MPI "${MPI_CXX_FOUND}")
install(TARGETS ibvr-bake RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
