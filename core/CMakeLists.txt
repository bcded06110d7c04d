configure_file(include/mimic/core/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/mimic/core/version.h @ONLY)

mimic_add_library(core
  SOURCES src/status.cc src/session.cc src/large_buffer.cc src/text_file.cc src/box_qp.cc
  PUBLIC_DEPS Eigen3::Eigen)
target_include_directories(mimic_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)
