// Draws the head with OpenGL 3.3 core: the skin and the parts around it, muscles and lines over it
// and marker dots, into whatever framebuffer is bound (an offscreen FBO or a window).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"
#include "mimic/viewer/camera.h"

namespace mimic::viewer {

// A triangle mesh drawn over the skin, such as one muscle. Triangles index `positions_mm`.
struct OverlayMesh {
  std::span<const Eigen::Vector3f> positions_mm{};
  std::span<const std::array<uint32_t, 3>> triangles{};
  bool highlighted = false;  // drawn solid yellow; the others pale and see-through
};

// One frame's state; the spans must stay valid for the Draw call only.
struct FaceFrame {
  // The whole head, in the FaceMesh's vertex order; empty draws no head, only overlays and dots.
  std::span<const Eigen::Vector3f> positions_mm{};
  std::span<const Eigen::Vector3f> normals{};     // one a vertex (face::ComputeVertexNormals)
  std::vector<OverlayMesh> muscles{};             // shown through the skin
  std::span<const Eigen::Vector3f> markers_mm{};  // cyan dots, hidden only by the skin itself
  // Magenta dots, a little larger and under the cyan ones, so captured markers can be told from
  // virtual markers on the skin and a virtual marker on its captured one shows as a ringed dot.
  std::span<const Eigen::Vector3f> captured_markers_mm{};
  // Line segments over the skin, such as the marker mesh's edges: thin and pale green, faint where
  // the skin hides them.
  std::span<const std::array<Eigen::Vector3f, 2>> lines_mm{};
};

// Owns the GL objects for one FaceMesh's topology: made with a current GL 3.3 core context and
// used and destroyed with that context current on the calling thread. The mesh's index buffers are
// uploaded once; Draw streams positions and normals into buffers it keeps, so after the first frame
// it allocates nothing while the sizes stay the same. Not thread-safe.
//
// Parts are shaded by name (IctFaceParts()): skin, inner mouth, gums and tongue, teeth, sclera
// and iris (an eyeball's first 770 vertices are its clear shell), eyelashes. Render helpers
// (lacrimal_fluid_*, eye_blend_*, eye_occlusion_*) are not drawn; any other name is drawn as skin.
class FaceRenderer {
 public:
  // Fails if no GL 3.3 core context is current, the shaders do not build, or a triangle indexes
  // past the mesh's vertices.
  static Result<std::unique_ptr<FaceRenderer>> Create(const face::FaceMesh& mesh);
  ~FaceRenderer();
  FaceRenderer(const FaceRenderer&) = delete;
  FaceRenderer& operator=(const FaceRenderer&) = delete;

  // Clears a width x height viewport of the bound framebuffer to the background and draws the
  // frame. `frame.positions_mm` and `frame.normals` must hold exactly the mesh's vertex count, or
  // both be empty.
  void Draw(const FaceFrame& frame, const Camera& camera, int width, int height);

 private:
  struct Gl;
  explicit FaceRenderer(std::unique_ptr<Gl> gl);
  std::unique_ptr<Gl> gl_;
};

}  // namespace mimic::viewer
