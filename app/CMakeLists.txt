find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(ALSA REQUIRED)

# What the commands share and the tests reach: the capture simulator.
mimic_add_library(app
  SOURCES src/asset_dir.cc src/simulation.cc src/natnet_replay.cc src/frame_sequence.cc src/latency_histogram.cc
    src/session_recording.cc
  PUBLIC_DEPS mimic::retarget mimic::tracking mimic::capture mimic::face mimic::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(mimic_app PRIVATE MIMIC_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

# The commands' rendering and video output, which the tests reach too; its headers are in src/.
add_library(mimic_app_render
  src/face_render.cc
  src/video_sink.cc
  src/retarget_render.cc
  src/visual_speech.cc
  src/live_pipeline.cc
  src/audio_capture.cc
  src/alsa_duplex.cc)
target_include_directories(mimic_app_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(mimic_app_render PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(mimic_app_render PUBLIC mimic::app mimic::retarget mimic::face mimic::viewer mimic::speech mimic::core
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads ALSA::ALSA)

add_executable(mimic
  src/main.cc
  src/info_command.cc
  src/convert_command.cc
  src/demo_command.cc
  src/pose_command.cc
  src/gallery_command.cc
  src/animate_command.cc
  src/rig_command.cc
  src/simulate_command.cc
  src/tracking_commands.cc
  src/retarget_commands.cc
  src/export_command.cc
  src/take_inputs.cc
  src/solve_command.cc
  src/poses_command.cc
  src/live_command.cc
  src/replay_command.cc
  src/calib_command.cc
  src/speak_command.cc
  src/feedback_command.cc)
target_compile_options(mimic PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(mimic PRIVATE mimic_app_render mimic::app mimic::speech mimic::tracking mimic::capture mimic::face mimic::viewer CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads ALSA::ALSA)
install(TARGETS mimic RUNTIME DESTINATION bin)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/ DESTINATION share/mimic/assets)
if(MIMIC_VIEWER_HAS_WINDOW)
  target_compile_definitions(mimic PRIVATE MIMIC_HAS_WINDOW=1)
endif()
