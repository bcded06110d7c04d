find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# What the commands share and the tests reach: the capture simulator.
mimic_add_library(app
  SOURCES src/simulation.cc
  PUBLIC_DEPS mimic::retarget mimic::tracking mimic::face mimic::core)

add_executable(mimic
  src/main.cc
  src/asset_dir.cc
  src/info_command.cc
  src/convert_command.cc
  src/demo_command.cc
  src/face_render.cc
  src/pose_command.cc
  src/gallery_command.cc
  src/animate_command.cc
  src/rig_command.cc
  src/simulate_command.cc
  src/tracking_commands.cc)
target_compile_options(mimic PRIVATE ${MIMIC_WARNING_FLAGS})
target_compile_definitions(mimic PRIVATE MIMIC_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
target_link_libraries(mimic PRIVATE mimic::app mimic::tracking mimic::capture mimic::face mimic::viewer CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
install(TARGETS mimic RUNTIME DESTINATION bin)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/ DESTINATION share/mimic/assets)
