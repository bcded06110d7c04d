# GLVND's libOpenGL + libEGL: GL without X for offscreen rendering; the same GL code runs in a GLFW
# window, with a Dear ImGui HUD, when GLFW is there.
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(PNG REQUIRED)
find_package(glfw3 3.3 QUIET)
if(glfw3_FOUND)
  # Debian's static libimgui.a, its GLFW and OpenGL3 backends compiled in; the OpenGL3 backend
  # loads libGL itself (dlopen).
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
endif()

set(_viewer_sources src/image.cc src/camera.cc src/face_renderer.cc src/offscreen.cc)
if(glfw3_FOUND)
  list(APPEND _viewer_sources src/window.cc)
endif()

mimic_add_library(viewer
  SOURCES ${_viewer_sources}
  PUBLIC_DEPS mimic::face mimic::core
  PRIVATE_DEPS OpenGL::OpenGL OpenGL::EGL PNG::PNG)
# Core-profile entry points come straight from libOpenGL, so no loader is needed.
target_compile_definitions(mimic_viewer PRIVATE GL_GLEXT_PROTOTYPES)
if(glfw3_FOUND)
  target_link_libraries(mimic_viewer PRIVATE PkgConfig::IMGUI glfw OpenGL::GL ${CMAKE_DL_LIBS})
endif()
# Tests and tools build the window's parts only when the library has it.
set(MIMIC_VIEWER_HAS_WINDOW ${glfw3_FOUND} PARENT_SCOPE)
