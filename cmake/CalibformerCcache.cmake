# ccache in front of the compiler; the sloppiness settings let it cache precompiled headers.
if(CALIBFORMER_USE_CCACHE)
  find_program(CALIBFORMER_CCACHE ccache)
  if(CALIBFORMER_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env
        "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
        ${CALIBFORMER_CCACHE})
  endif()
endif()
