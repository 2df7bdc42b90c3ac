# ccache in front of the compiler; the sloppiness settings let it cache precompiled headers, and
# the base folder makes its paths relative, so that another clone of the tree (CI's, a fresh
# one) finds the objects this one compiled.
if(CALIBFORMER_USE_CCACHE)
  find_program(CALIBFORMER_CCACHE ccache)
  if(CALIBFORMER_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env
        "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
        "CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}"
        ${CALIBFORMER_CCACHE})
  endif()
endif()
