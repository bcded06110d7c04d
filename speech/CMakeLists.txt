# libsndfile (Debian's libsndfile1-dev ships a pkg-config file but no CMake package).
find_package(PkgConfig REQUIRED)
pkg_check_modules(MIMIC_SNDFILE REQUIRED IMPORTED_TARGET sndfile)

mimic_add_library(speech
  SOURCES
    src/audio.cc
    src/textgrid.cc
    src/phones.cc
    src/utterance.cc
    src/pitch.cc
    src/pitch_marks.cc
    src/intensity.cc
    src/manipulation.cc
    src/psola.cc
    src/emotion.cc
    src/prosody.cc
    src/plot.cc
    src/expressive.cc
    src/feedback.cc
  PUBLIC_DEPS mimic::core
  PRIVATE_DEPS PkgConfig::MIMIC_SNDFILE opencv::core opencv::imgproc opencv::imgcodecs)
