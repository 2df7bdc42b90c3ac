# OpenCV core/imgproc/imgcodecs as one imported target `calibformer_opencv`.
# Debian's per-module -dev packages ship headers and libraries but no OpenCVConfig.cmake (that
# comes with the 60-package libopencv-dev), so fall back to finding the files directly.
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
add_library(calibformer_opencv INTERFACE IMPORTED)
if(OpenCV_FOUND)
  target_link_libraries(calibformer_opencv INTERFACE ${OpenCV_LIBS})
  target_include_directories(calibformer_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
else()
  find_path(CALIBFORMER_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  foreach(_m core imgproc imgcodecs)
    find_library(CALIBFORMER_OPENCV_${_m} NAMES opencv_${_m} REQUIRED)
    target_link_libraries(calibformer_opencv INTERFACE ${CALIBFORMER_OPENCV_${_m}})
  endforeach()
  target_include_directories(calibformer_opencv SYSTEM INTERFACE ${CALIBFORMER_OPENCV_INCLUDE})
endif()

# calib3d and ccalib (omnidir), for the tests that check the camera models against OpenCV's
# projectPoints; the library itself never links them.
add_library(calibformer_opencv_calib INTERFACE IMPORTED)
target_link_libraries(calibformer_opencv_calib INTERFACE calibformer_opencv)
foreach(_m calib3d ccalib features2d flann)
  find_library(CALIBFORMER_OPENCV_${_m} NAMES opencv_${_m})
  if(CALIBFORMER_OPENCV_${_m})
    target_link_libraries(calibformer_opencv_calib INTERFACE ${CALIBFORMER_OPENCV_${_m}})
  endif()
endforeach()
