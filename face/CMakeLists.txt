mimic_add_library(face
  SOURCES src/obj_mesh.cc src/face_mesh.cc src/jaw.cc src/eyes.cc src/rig_definition.cc src/rig.cc
    src/triangle_queries.cc src/animation.cc src/rig_fit.cc src/gltf.cc src/pose_library.cc src/speech_animation.cc
  PUBLIC_DEPS mimic::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
