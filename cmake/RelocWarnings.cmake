# Strict warnings for our own targets only (third-party headers are SYSTEM includes).
function(reloc_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
    -Wno-unused-parameter)
  if(RELOC_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
