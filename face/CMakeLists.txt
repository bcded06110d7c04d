mimic_add_library(face
  SOURCES src/obj_mesh.cc src/face_mesh.cc src/jaw.cc src/eyes.cc
  PUBLIC_DEPS mimic::core)
