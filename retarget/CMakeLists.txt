# Delaunay triangulation of the marker mesh comes from OpenCV's imgproc (Debian's
# libopencv-imgproc-dev, which ships no CMake package of its own).
find_path(MIMIC_OPENCV_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(MIMIC_OPENCV_CORE opencv_core REQUIRED)
find_library(MIMIC_OPENCV_IMGPROC opencv_imgproc REQUIRED)

mimic_add_library(retarget
  SOURCES src/marker_set.cc src/similarity.cc src/cylinder.cc src/surface_binding.cc src/marker_mesh.cc
    src/retargeter.cc src/evaluation.cc src/marker_set_fit.cc src/retarget_take.cc src/activation_solver.cc src/blendshape_mapping.cc src/morph_basis.cc
  PUBLIC_DEPS mimic::face mimic::tracking mimic::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${MIMIC_OPENCV_IMGPROC} ${MIMIC_OPENCV_CORE})
target_include_directories(mimic_retarget SYSTEM PRIVATE ${MIMIC_OPENCV_INCLUDE_DIR})
