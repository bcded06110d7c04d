mimic_add_library(tracking
  SOURCES src/marker_template.cc src/rigid_transform.cc src/rigid_fit.cc src/assignment.cc
    src/registration.cc src/labeler.cc src/stabilized_take.cc
    src/cleaner.cc src/online_tracker.cc src/score.cc
  PUBLIC_DEPS mimic::core)
