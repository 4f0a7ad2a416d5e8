# ibvr_set_warnings(target): the project's warning flags for g++ 12 and clang 14.
function(ibvr_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    # clang has no -Wshadow=local; plain -Wshadow is the closest and the code is clean under it.
    target_compile_options(${target} PRIVATE -Wshadow)
  else()
    target_compile_options(${target} PRIVATE -Wshadow=local)
  endif()
  if(IBVR_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
