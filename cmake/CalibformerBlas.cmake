# Debian's Ceres and the FindSuiteSparse it ships link the BLAS that CMake's FindBLAS finds
# first: ATLAS, as libf77blas.so and libatlas.so. Linked directly, libf77blas comes before
# libblas.so.3 (OpenBLAS through Debian's alternatives) in the process's symbol search order, so
# every Fortran BLAS call of the process, LibTorch's batched matrix products too, ran on ATLAS:
# the network's forward pass took 1.8x as long (docs/experiments/blas_link_order.md). Ceres and
# SuiteSparse need only the standard BLAS symbols, which libblas provides: each BLAS-carrying
# target here links libblas.so in libf77blas.so's place, and not libatlas.so. A no-op where no
# target names ATLAS (an official LibTorch build with its own Ceres).
function(calibformer_link_blas_not_atlas target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(libs ${target} INTERFACE_LINK_LIBRARIES)
  if(NOT libs)
    return()
  endif()
  list(TRANSFORM libs REPLACE "/libf77blas\\.so$" "/libblas.so")
  list(FILTER libs EXCLUDE REGEX "/libatlas\\.so$")
  list(REMOVE_DUPLICATES libs)
  set_target_properties(${target} PROPERTIES INTERFACE_LINK_LIBRARIES "${libs}")
endfunction()

foreach(_target Ceres::ceres BLAS::BLAS LAPACK::LAPACK SuiteSparse::Config)
  calibformer_link_blas_not_atlas(${_target})
endforeach()
