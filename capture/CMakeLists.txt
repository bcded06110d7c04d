# The sync box and USB serial numbers (usb_libusb.cc); Debian's libusb-1.0-0-dev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MIMIC_LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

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
    src/v4l2_io.cc
    src/v4l2_camera.cc
    src/v4l2_camera_set.cc
    src/v4l2_mjpeg.cc
    src/exposure_grouper.cc
    src/usb_transport.cc
    src/usb_libusb.cc
    src/sync_box_protocol.cc
    src/sync_box.cc
    src/synthetic_cameras.cc
    src/blob_detector.cc
    src/triangulation.cc
    src/camera_markers.cc
    src/camera_recording.cc
  PUBLIC_DEPS mimic::core mimic::calib
  PRIVATE_DEPS opencv::imgproc opencv::core opencv::imgcodecs PkgConfig::MIMIC_LIBUSB)

