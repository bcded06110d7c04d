find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

add_library(mimic_test_support INTERFACE)
target_include_directories(mimic_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

mimic_add_test(core_test
  SOURCES core/session_test.cc core/status_test.cc core/spsc_ring_test.cc core/triple_buffer_test.cc core/box_qp_test.cc
  DEPS mimic::core mimic_test_support)

mimic_add_test(speech_test
  SOURCES speech/audio_test.cc speech/textgrid_test.cc speech/phones_test.cc speech/utterance_test.cc
    speech/pitch_test.cc speech/intensity_test.cc speech/psola_test.cc speech/prosody_test.cc
    speech/feedback_test.cc speech/expressive_test.cc
  DEPS mimic::speech mimic_test_support)

mimic_add_test(calib_test
  SOURCES calib/bundle_adjustment_test.cc calib/wand_test.cc calib/floor_frame_test.cc
    calib/board_test.cc calib/tag_detector_test.cc calib/intrinsics_test.cc calib/calibration_test.cc
  DEPS mimic::calib mimic_test_support opencv::core opencv::imgproc opencv::imgcodecs)

# GCC 12 at -O1 with the sanitizers reports -Wmaybe-uninitialized inside <regex> (a libstdc++
# false positive), which the golden test's parser of the SDK client's printout uses.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(capture/natnet_test.cc PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
mimic_add_test(capture_test
  SOURCES capture/c3d_reference_test.cc capture/c3d_writer_test.cc capture/text_export_test.cc
    capture/replay_source_test.cc
    capture/c3d_bad_input_test.cc
    capture/journal_test.cc
    capture/natnet_test.cc
    capture/vmc_test.cc
  DEPS mimic::capture mimic::retarget mimic_test_support nlohmann_json::nlohmann_json OpenSSL::Crypto)

# The V4L2 cameras against a fake kernel; tests/vivid runs them against the real one. The sync
# box against a fake USB bus.
mimic_add_test(camera_capture_test
  SOURCES capture/v4l2_camera_test.cc capture/fake_v4l2_io.cc
    capture/sync_box_test.cc capture/fake_usb_transport.cc
  DEPS mimic::capture)

# The sync box through libusb itself, against a USB device umockdev emulates; umockdev-wrapper
# preloads its library, which the sanitizers' runtimes do not allow, so only in plain builds.
if(NOT MIMIC_SANITIZE)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(MIMIC_UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
  find_program(MIMIC_UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)
  add_executable(sync_box_umockdev_test capture/sync_box_umockdev_test.cc)
  target_compile_options(sync_box_umockdev_test PRIVATE ${MIMIC_WARNING_FLAGS})
  target_link_libraries(sync_box_umockdev_test
    PRIVATE mimic::capture PkgConfig::MIMIC_UMOCKDEV GTest::gmock GTest::gtest_main)
  add_test(NAME sync_box_umockdev_test
    COMMAND ${MIMIC_UMOCKDEV_WRAPPER} $<TARGET_FILE:sync_box_umockdev_test>)
endif()

mimic_add_test(cameras_test
  SOURCES capture/synthetic_cameras_test.cc capture/triangulation_test.cc capture/camera_recording_test.cc
  DEPS mimic::capture mimic_test_support)

mimic_add_test(app_test
  SOURCES app/cli_test.cc app/visual_speech_test.cc
  DEPS mimic_app_render mimic::capture mimic::viewer mimic::speech mimic_test_support nlohmann_json::nlohmann_json)
target_compile_definitions(app_test PRIVATE MIMIC_BINARY="$<TARGET_FILE:mimic>"
  MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
add_dependencies(app_test mimic)

# The live appliance over loopback UDP: its threads also run under TSan in CI.
mimic_add_test(live_test
  SOURCES app/live_test.cc
  DEPS mimic_app_render mimic::capture mimic::speech mimic_test_support nlohmann_json::nlohmann_json)
target_compile_definitions(live_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  MIMIC_BINARY="$<TARGET_FILE:mimic>")
add_dependencies(live_test mimic)

mimic_add_test(face_test
  SOURCES face/obj_mesh_test.cc face/face_mesh_test.cc face/jaw_test.cc face/eyes_test.cc
    face/rig_test.cc face/rig_targets_test.cc face/animation_test.cc face/gltf_test.cc face/speech_animation_test.cc
  DEPS mimic::face mimic_test_support nlohmann_json::nlohmann_json)
target_compile_definitions(face_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

mimic_add_test(viewer_test
  SOURCES viewer/image_test.cc viewer/camera_test.cc viewer/offscreen_test.cc
  DEPS mimic::viewer mimic_test_support)
target_compile_definitions(viewer_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
# Its own binary: the GLX driver GLFW loads leaks and is unloaded before LeakSanitizer looks.
if(MIMIC_VIEWER_HAS_WINDOW)
  mimic_add_test(viewer_window_test SOURCES viewer/window_test.cc DEPS mimic::viewer)
endif()

# One process: most tests read the same 30 s simulated takes, made once.
mimic_add_test(simulation_test
  SOURCES app/simulation_test.cc app/tracking_accuracy_test.cc
  DEPS mimic::app mimic_test_support
  ONE_PROCESS)
target_compile_definitions(simulation_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

mimic_add_test(tracking_test
  SOURCES tracking/formats_test.cc tracking/geometry_test.cc tracking/cleaner_test.cc
    tracking/real_capture_test.cc
  DEPS mimic::tracking mimic::capture mimic_test_support)
# White-box tests of the internal assignment, grid and registration.
target_include_directories(tracking_test PRIVATE ${PROJECT_SOURCE_DIR}/tracking/src)

# One process each: the tests share simulated takes. The accuracy suite drives whole takes (about
# 20 s normally); CI runs it in the plain build only, the sanitizers see the same code through
# retarget_test.
mimic_add_test(retarget_test
  SOURCES retarget/retarget_test.cc retarget/morph_basis_test.cc retarget/activation_test.cc
  DEPS mimic::retarget mimic::app mimic_test_support
  ONE_PROCESS)
target_compile_definitions(retarget_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
mimic_add_test(retarget_accuracy_test
  SOURCES retarget/retarget_accuracy_test.cc
  DEPS mimic::retarget mimic::app mimic::capture mimic_test_support
  ONE_PROCESS)
target_compile_definitions(retarget_accuracy_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

# One process: the tests share one simulated take, driven once.
mimic_add_test(retarget_render_test
  SOURCES app/retarget_render_test.cc
  DEPS mimic_app_render mimic_test_support
  ONE_PROCESS)
target_compile_definitions(retarget_render_test PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")

# `mimic export` read by real glTF readers (tests/web): the Khronos validator, and three.js in
# headless Chromium. Without node, Chromium or tests/web/node_modules it skips, or fails where CI
# is set.
add_test(NAME web_gltf_export
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/web/run_export_test.sh $<TARGET_FILE:mimic>
    ${CMAKE_CURRENT_BINARY_DIR}/web_gltf_export)
set_tests_properties(web_gltf_export PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
