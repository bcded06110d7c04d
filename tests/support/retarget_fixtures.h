// What the retarget tests share: the shipped layout's marker set and its neutral template.
#pragma once

#include "mimic/retarget/marker_set.h"
#include "support/ict_rig.h"
#include "support/simulated_takes.h"

namespace mimic::testing {

inline const retarget::MarkerSet& ShippedLayoutMarkerSet() {
  static const auto* set = new retarget::MarkerSet(
      app::MarkerSetFromLayout(ShippedIctRig().mesh(), "generic_neutral_mesh.obj", ShippedLayout()));
  return *set;
}

// The template of a simulated take: the shipped layout on the neutral face, in a capture volume.
inline const tracking::MarkerTemplate& NeutralTemplate() {
  static const auto* t =
      new tracking::MarkerTemplate(Simulate(0.05, 1, app::FaultLevel::kNone).marker_template);
  return *t;
}

}  // namespace mimic::testing

namespace mimic::testing {

// A performer whose face is not the model's: the shipped head widened, lengthened and bent by a
// smooth map (about 7 % wider, 4 % longer, the profile bowed by a few mm), with the rig's
// landmarks moved the same way, so the rig builds on it as on the model.
inline Eigen::Vector3f ActorShape(const Eigen::Vector3f& p) {
  return {p.x() * (1.07f + 0.0006f * p.y()),
          1.04f * p.y() - 0.00025f * p.x() * p.x(),
          p.z() + 2.5f * std::sin(p.y() / 35.0f) + 0.02f * p.y()};
}

inline const face::FaceRig& ActorRig() {
  static const face::FaceRig* rig = [] {
    auto* mesh = new face::FaceMesh(ShippedIctRig().mesh());
    for (auto& p : mesh->rest_positions_mm) p = ActorShape(p);
    face::RigDefinition def = ShippedIctRig().definition();
    auto move_muscle = [](face::MuscleDefinition* m) {
      for (auto& row : m->skin_points_mm) {
        for (auto& p : row) p = ActorShape(p);
      }
      m->contraction.origin_mm = ActorShape(m->contraction.origin_mm);
      m->contraction.centre_mm = ActorShape(m->contraction.centre_mm);
    };
    for (auto& m : def.muscles) move_muscle(&m);
    move_muscle(&def.jaw.muscle);
    def.jaw.hinge.pivot_mm = ActorShape(def.jaw.hinge.pivot_mm);
    def.tongue.root_mm = ActorShape(def.tongue.root_mm);
    def.tongue.tip_mm = ActorShape(def.tongue.tip_mm);
    for (auto& xy : def.lips.line_xy_mm) xy = ActorShape(Eigen::Vector3f(xy.x(), xy.y(), 0.0f)).head<2>();
    auto built = face::FaceRig::Build(*mesh, def);
    if (!built.ok()) {
      std::cerr << built.status().ToString() << "\n";
      std::abort();
    }
    return new face::FaceRig(std::move(built.value()));
  }();
  return *rig;
}

inline app::SimulatedCapture SimulateActor(double seconds, uint64_t seed) {
  app::SimulationOptions options;
  options.seconds = seconds;
  options.seed = seed;
  options.faults = app::FaultLevel::kNone;
  auto capture = app::SimulateCapture(ActorRig(), ShippedLayout(), options);
  if (!capture.ok()) {
    std::cerr << capture.status().ToString() << "\n";
    std::abort();
  }
  return std::move(capture.value());
}

}  // namespace mimic::testing
