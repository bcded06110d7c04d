# Helpers every module uses, so warnings, sanitizers and include layout stay uniform.

set(MIMIC_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wimplicit-fallthrough)
# GCC 12 at -O3 reports -Wrestrict inside libstdc++ for `"text" + std::string` (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND MIMIC_WARNING_FLAGS -Wno-restrict)
endif()
if(MIMIC_WERROR)
  list(APPEND MIMIC_WARNING_FLAGS -Werror)
endif()

if(MIMIC_SANITIZE)
  if(MIMIC_SANITIZE STREQUAL "thread")
    set(_mimic_san_flags -fsanitize=thread)
  else()
    set(_mimic_san_flags -fsanitize=${MIMIC_SANITIZE} -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${_mimic_san_flags} -fno-omit-frame-pointer)
  add_link_options(${_mimic_san_flags})
  if(MIMIC_SANITIZE MATCHES "address")
    # Debian's Ceres is a static library built without ASan, and its copies of Eigen's inline
    # allocator take malloc as aligned; under ASan Eigen's own copies do not and free through a
    # header they put before the block. The linker keeps one copy of each, so a vector allocated
    # by one and freed by the other overflows. Both take malloc as aligned (16 bytes, as ASan's is).
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endif()

if(MIMIC_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MIMIC_BUILD_FUZZERS needs clang for libFuzzer: configure with CXX=clang++")
  endif()
  # Coverage instrumentation in every library, so the fuzzers see the code they reach.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# mimic_add_library(<module> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target mimic_<module> with alias mimic::<module>; public headers live in
# <module>/include/mimic/<module>/.
function(mimic_add_library module)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(mimic_${module} ${ARG_SOURCES})
  add_library(mimic::${module} ALIAS mimic_${module})
  target_include_directories(mimic_${module}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_options(mimic_${module} PRIVATE ${MIMIC_WARNING_FLAGS})
  target_link_libraries(mimic_${module} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# mimic_add_test(<name> SOURCES ... DEPS ... [ONE_PROCESS]): one GoogleTest executable per module.
# Each test runs as its own ctest test, unless ONE_PROCESS: then the binary runs once, for suites
# whose tests share expensive fixtures built once per process (simulated takes).
function(mimic_add_test name)
  cmake_parse_arguments(ARG "ONE_PROCESS" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${MIMIC_WARNING_FLAGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest_main)
  # Defaults for tests run straight from the build tree; the environment variables of the same
  # names override them.
  target_compile_definitions(${name} PRIVATE
    MIMIC_TEST_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/tests/data"
    MIMIC_SHARED_C3D_DIR_DEFAULT="${MIMIC_SHARED_C3D_DIR}"
    MIMIC_SHARED_FACE_DIR_DEFAULT="${MIMIC_SHARED_FACE_DIR}")
  if(ARG_ONE_PROCESS)
    add_test(NAME ${name} COMMAND ${name})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# mimic_add_fuzzer(<name> DEPS ...): the libFuzzer target <name> from <name>.cc in the calling
# folder; MIMIC_ASSET_DIR points at the shipped assets for targets that need the rig.
function(mimic_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE ${MIMIC_WARNING_FLAGS})
  target_compile_definitions(${name} PRIVATE MIMIC_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()
