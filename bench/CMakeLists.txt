find_package(benchmark REQUIRED)

add_executable(mimic_bench c3d_bench.cc face_bench.cc viewer_bench.cc tracking_bench.cc retarget_bench.cc)
target_compile_options(mimic_bench PRIVATE ${MIMIC_WARNING_FLAGS})
target_compile_definitions(mimic_bench PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
target_link_libraries(mimic_bench PRIVATE mimic::capture mimic::face mimic::viewer mimic::tracking mimic::retarget mimic::app benchmark::benchmark)
target_include_directories(mimic_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
