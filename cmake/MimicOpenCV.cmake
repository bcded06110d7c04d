# Debian's per-module OpenCV packages (libopencv-imgproc-dev, ...) ship no CMake package of their
# own: one imported target per module mimic uses, opencv::<module>.
find_path(MIMIC_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc calib3d imgcodecs)
  find_library(MIMIC_OPENCV_${module} opencv_${module} REQUIRED)
  add_library(opencv::${module} SHARED IMPORTED)
  set_target_properties(opencv::${module} PROPERTIES
    IMPORTED_LOCATION "${MIMIC_OPENCV_${module}}"
    INTERFACE_INCLUDE_DIRECTORIES "${MIMIC_OPENCV_INCLUDE_DIR}")
endforeach()
