find_package(benchmark REQUIRED)

add_executable(mimic_bench calib_bench.cc camera_bench.cc c3d_bench.cc face_bench.cc viewer_bench.cc tracking_bench.cc retarget_bench.cc vmc_bench.cc speech_bench.cc visual_speech_bench.cc)
target_compile_options(mimic_bench PRIVATE ${MIMIC_WARNING_FLAGS})
target_compile_definitions(mimic_bench PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  MIMIC_SPEECH_DATA="${PROJECT_SOURCE_DIR}/tests/data/speech")
target_link_libraries(mimic_bench PRIVATE mimic::capture mimic::face mimic::viewer mimic::tracking mimic::retarget mimic::app mimic_app_render mimic::speech benchmark::benchmark)
target_include_directories(mimic_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# The board detector's views are warped with OpenCV (tests/calib/board_views.h).
target_sources(mimic_bench PRIVATE tag_detector_bench.cc)
target_link_libraries(mimic_bench PRIVATE opencv::imgproc opencv::core)

# The live pipeline end to end over loopback UDP (its threads, queues and sockets): figures printed
# as tables, not Google Benchmark.
find_package(Threads REQUIRED)
add_executable(mimic_live_bench live_bench.cc)
target_compile_options(mimic_live_bench PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(mimic_live_bench PRIVATE mimic_app_render mimic::capture Threads::Threads)
# The end-to-end VMC figure runs `mimic live` as a separate process.
target_compile_definitions(mimic_live_bench PRIVATE MIMIC_BINARY="$<TARGET_FILE:mimic>")
add_dependencies(mimic_live_bench mimic)
