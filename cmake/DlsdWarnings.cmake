# dlsd_enable_warnings(<target>): per-target warnings, -Werror behind DLSD_WERROR.
function(dlsd_enable_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual)
  if(DLSD_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(DLSD_FORCE_ASSERTS)
    target_compile_options(${target} PRIVATE -UNDEBUG)
  endif()
endfunction()
