# libFuzzer targets. Configure with clang and MIMIC_BUILD_FUZZERS=ON; scripts/fuzz builds and runs
# them.
mimic_add_fuzzer(c3d_reader_fuzz DEPS mimic::capture)
mimic_add_fuzzer(journal_fuzz DEPS mimic::capture)
mimic_add_fuzzer(natnet_fuzz DEPS mimic::capture)
mimic_add_fuzzer(osc_fuzz DEPS mimic::capture)
mimic_add_fuzzer(sync_box_fuzz DEPS mimic::capture)
mimic_add_fuzzer(obj_parser_fuzz DEPS mimic::face)
mimic_add_fuzzer(rig_definition_fuzz DEPS mimic::face)
mimic_add_fuzzer(keys_fuzz DEPS mimic::face)
mimic_add_fuzzer(tracking_csv_fuzz DEPS mimic::tracking)
mimic_add_fuzzer(retarget_formats_fuzz DEPS mimic::retarget)
mimic_add_fuzzer(calibration_file_fuzz DEPS mimic::calib)
mimic_add_fuzzer(textgrid_fuzz DEPS mimic::speech)
