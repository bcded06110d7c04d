cmake_minimum_required(VERSION 3.25)
project(mimic VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MIMIC_WERROR "Treat warnings in mimic's own code as errors" ON)
set(MIMIC_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address,undefined' or 'thread'")
option(MIMIC_BUILD_TESTS "Build the unit and integration tests" ON)
option(MIMIC_BUILD_BENCHMARKS "Build the Google Benchmark targets in bench/" ON)
option(MIMIC_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
# Where the GPL-licensed sample files live; tests that need them skip when it is absent.
set(MIMIC_SHARED_C3D_DIR "${PROJECT_SOURCE_DIR}/../shared/data/c3d" CACHE PATH
    "Folder with the externally held C3D samples and their reference dumps")
set(MIMIC_SHARED_FACE_DIR "${PROJECT_SOURCE_DIR}/../shared/data/face" CACHE PATH
    "Folder with the face model's artist targets (ict-facekit/*.obj), too large to ship")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(MimicTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)

add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(tracking)
add_subdirectory(face)
add_subdirectory(retarget)
add_subdirectory(viewer)
add_subdirectory(app)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(MIMIC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(MIMIC_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
