mimic_add_library(capture
  SOURCES
    src/byte_source.cc
    src/c3d_parameters.cc
    src/c3d_reader.cc
    src/c3d_writer.cc
    src/text_export.cc
    src/replay_source.cc
  PUBLIC_DEPS mimic::core)
