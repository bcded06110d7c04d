mimic_add_library(core
  SOURCES src/status.cc src/session.cc
  PUBLIC_DEPS Eigen3::Eigen)
