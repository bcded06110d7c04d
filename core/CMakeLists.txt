find_package(nlohmann_json 3 REQUIRED)
configure_file(include/mimic/core/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/mimic/core/version.h @ONLY)

mimic_add_library(core
  SOURCES src/status.cc src/session.cc src/large_buffer.cc src/text_file.cc src/box_qp.cc src/json_text.cc
  PUBLIC_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
target_include_directories(mimic_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
