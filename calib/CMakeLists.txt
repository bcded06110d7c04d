find_path(MIMIC_APRILTAG_INCLUDE_DIR apriltag/apriltag.h REQUIRED)
find_library(MIMIC_APRILTAG_LIBRARY apriltag REQUIRED)
find_package(Ceres REQUIRED)

mimic_add_library(calib
  SOURCES
    src/camera_model.cc
    src/calibration.cc
    src/board.cc
    src/board_print.cc
    src/tag_detector.cc
    src/intrinsics.cc
    src/extrinsics.cc
    src/bundle_adjustment.cc
    src/wand.cc
    src/floor_frame.cc
    src/robust_solver.cc
    src/triangulation.cc
  PUBLIC_DEPS mimic::core
  PRIVATE_DEPS opencv::core opencv::imgproc opencv::calib3d opencv::imgcodecs ${MIMIC_APRILTAG_LIBRARY}
    Ceres::ceres)
# libapriltag 3.3 (Debian's libapriltag-dev ships a pkg-config file but no CMake package).
target_include_directories(mimic_calib SYSTEM PRIVATE ${MIMIC_APRILTAG_INCLUDE_DIR})
