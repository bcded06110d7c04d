# libFuzzer targets. Configure with clang and MIMIC_BUILD_FUZZERS=ON; scripts/fuzz builds and runs
# them.
add_executable(c3d_reader_fuzz c3d_reader_fuzz.cc)
target_compile_options(c3d_reader_fuzz PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(c3d_reader_fuzz PRIVATE mimic::capture)
target_link_options(c3d_reader_fuzz PRIVATE -fsanitize=fuzzer)

add_executable(obj_parser_fuzz obj_parser_fuzz.cc)
target_compile_options(obj_parser_fuzz PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(obj_parser_fuzz PRIVATE mimic::face)
target_link_options(obj_parser_fuzz PRIVATE -fsanitize=fuzzer)

add_executable(rig_definition_fuzz rig_definition_fuzz.cc)
target_compile_options(rig_definition_fuzz PRIVATE ${MIMIC_WARNING_FLAGS})
target_link_libraries(rig_definition_fuzz PRIVATE mimic::face)
target_link_options(rig_definition_fuzz PRIVATE -fsanitize=fuzzer)

add_executable(keys_fuzz keys_fuzz.cc)
target_compile_options(keys_fuzz PRIVATE ${MIMIC_WARNING_FLAGS})
target_compile_definitions(keys_fuzz PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
target_link_libraries(keys_fuzz PRIVATE mimic::face)
target_link_options(keys_fuzz PRIVATE -fsanitize=fuzzer)
