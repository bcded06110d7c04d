// The GL core-profile API. CMake defines GL_GLEXT_PROTOTYPES, so every entry point up to 4.6 is a
// plain call into GLVND's libOpenGL, whichever of EGL or GLX made the context current.
#pragma once

#include <GL/glcorearb.h>
