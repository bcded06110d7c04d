mimic_add_library(capture
  SOURCES
    src/byte_source.cc
    src/c3d_parameters.cc
    src/c3d_reader.cc
    src/c3d_writer.cc
    src/durable_file.cc
    src/journal.cc
    src/text_export.cc
    src/replay_source.cc
    src/udp.cc
    src/natnet.cc
    src/natnet_client.cc
    src/natnet_server.cc
    src/osc.cc
    src/vmc.cc
  PUBLIC_DEPS mimic::core)
