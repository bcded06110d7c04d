// The eyeballs: rigid spheres that turn about their centres to look at a target. Centres and
// radii are fitted to each eyeball's clear outer shell at load, so any head with eyeball parts works.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>

#include "mimic/core/status.h"
#include "mimic/face/face_mesh.h"

namespace mimic::face {

struct Eyeball {
  MeshPart part;
  Eigen::Vector3f centre_mm = Eigen::Vector3f::Zero();
  float radius_mm = 0.0f;
  Eigen::Vector3f rest_gaze = Eigen::Vector3f::UnitZ();  // unit, centre through the cornea at rest
};

// Fits a sphere (least squares) to the first `shell_vertices` vertices of `part`, the clear shell
// over the eyeball (the ICT eyes: 770 shell vertices, then the 800 of the eyeball with its iris), and
// takes the rest gaze through the shell's cornea bulge.
Result<Eyeball> FitEyeball(const FaceMesh& mesh, const MeshPart& part, uint32_t shell_vertices);

// The rotation about the eye's centre that turns its rest gaze towards `target_mm`.
Eigen::Quaternionf GazeRotation(const Eyeball& eye, const Eigen::Vector3f& target_mm);

// Moves the eyeball's vertices from `rest` into `out` by `rotation` about its centre.
void RotateEyeball(const Eyeball& eye,
                   const Eigen::Quaternionf& rotation,
                   std::span<const Eigen::Vector3f> rest,
                   std::span<Eigen::Vector3f> out);

}  // namespace mimic::face
