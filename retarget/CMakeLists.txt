# Delaunay triangulation of the marker mesh comes from OpenCV's imgproc.

mimic_add_library(retarget
  SOURCES src/marker_set.cc src/similarity.cc src/cylinder.cc src/surface_binding.cc src/marker_mesh.cc
    src/retargeter.cc src/evaluation.cc src/marker_set_fit.cc src/retarget_take.cc src/activation_solver.cc src/blendshape_mapping.cc src/morph_basis.cc
  PUBLIC_DEPS mimic::face mimic::tracking mimic::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv::imgproc opencv::core)
