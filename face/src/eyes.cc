#include "mimic/face/eyes.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace mimic::face {

Result<Eyeball> FitEyeball(const FaceMesh& mesh, const MeshPart& part, uint32_t shell_vertices) {
  if (shell_vertices < 4 || shell_vertices >= part.vertex_count ||
      part.first_vertex + part.vertex_count > mesh.rest_positions_mm.size()) {
    return InvalidArgument("eyeball '" + part.name +
                           "': needs at least 4 shell vertices and the eyeball after them");
  }
  // |p|^2 = 2 c.p + (r^2 - |c|^2) is linear in c and k = r^2 - |c|^2.
  Eigen::MatrixXd a(shell_vertices, 4);
  Eigen::VectorXd b(shell_vertices);
  for (uint32_t i = 0; i < shell_vertices; ++i) {
    const Eigen::Vector3d p = mesh.rest_positions_mm[part.first_vertex + i].cast<double>();
    a.row(i) << 2.0 * p.x(), 2.0 * p.y(), 2.0 * p.z(), 1.0;
    b(i) = p.squaredNorm();
  }
  const Eigen::Vector4d x = a.colPivHouseholderQr().solve(b);
  const Eigen::Vector3d centre = x.head<3>();
  const double r2 = x(3) + centre.squaredNorm();
  if (!(r2 > 0.0) || !centre.allFinite()) {
    return DataLoss("eyeball '" + part.name + "': its shell vertices do not lie on a sphere");
  }
  Eyeball eye;
  eye.part = part;
  eye.centre_mm = centre.cast<float>();
  eye.radius_mm = float(std::sqrt(r2));
  // The cornea bulges out of the shell's sphere: the gaze runs from the centre through the bulge,
  // each shell vertex weighted by how far it stands out.
  Eigen::Vector3d gaze = Eigen::Vector3d::Zero();
  const double radius = std::sqrt(r2);
  for (uint32_t i = 0; i < shell_vertices; ++i) {
    const Eigen::Vector3d d = mesh.rest_positions_mm[part.first_vertex + i].cast<double>() - centre;
    gaze += std::max(0.0, d.norm() - radius) * d.normalized();
  }
  if (!(gaze.norm() > 1e-9))
    return DataLoss("eyeball '" + part.name + "': its shell has no cornea bulge to look through");
  eye.rest_gaze = gaze.normalized().cast<float>();
  return eye;
}

Eigen::Quaternionf GazeRotation(const Eyeball& eye, const Eigen::Vector3f& target_mm) {
  const Eigen::Vector3f to_target = target_mm - eye.centre_mm;
  if (!(to_target.norm() > 1e-3f)) return Eigen::Quaternionf::Identity();
  return Eigen::Quaternionf::FromTwoVectors(eye.rest_gaze, to_target.normalized());
}

void RotateEyeball(const Eyeball& eye,
                   const Eigen::Quaternionf& rotation,
                   std::span<const Eigen::Vector3f> rest,
                   std::span<Eigen::Vector3f> out) {
  const Eigen::Matrix3f r = rotation.toRotationMatrix();
  const uint32_t end = eye.part.first_vertex + eye.part.vertex_count;
  for (uint32_t v = eye.part.first_vertex; v < end && v < rest.size(); ++v) {
    out[v] = eye.centre_mm + r * (rest[v] - eye.centre_mm);
  }
}

}  // namespace mimic::face
