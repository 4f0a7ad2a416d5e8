# samples/: small programs a host-app author reads first.
if(NOT TARGET ibvr_runtime)
  return()
endif()
foreach(d render view embed headless)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
