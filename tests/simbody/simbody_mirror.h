// Builds the same multibody system in Simbody 3.7 as a compiled FAST model, and maps states, loads
// and accelerations between the two conventions (an independent engine for tests and benchmarks).
//
// Conventions mapped (FAST: src/fast/dynamics/model.h; Simbody: MobilizedBody_*.h):
//   pin     both rotate about F.z = M.z; q and u identical.
//   slider  FAST translates along F.z, Simbody along F.x: both Simbody frames are F*R_xz and M*R_xz,
//           where R_xz maps x to z; q and u identical.
//   ball    q identical (quaternion R_FM, scalar first). FAST u = w_FM in M, Simbody u = w_FM in F:
//           u_S = R_FM u_F, udot_S = R_FM udot_F, tau_S = R_FM tau_F.
//   free    q identical ([quaternion, p_FM in F]). FAST u = [w_FM in M, v_FM in M], Simbody
//           u = [w_FM in F, v_FM in F]: v_S = R_FM v_F, vdot_S = R_FM (vdot_F + w_F x v_F).
// Mass properties: Simbody takes the inertia about the body origin (shifted from the COM here).
//
// Simbody 3.7's headers do not compile as C++20 (ambiguous reversed operator== on its index
// types), so they stay inside simbody_mirror.cc, which is built as C++17; this header is Eigen only.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "fast/dynamics/model.h"
#include "fast/dynamics/multibody.h"

namespace fast::simbody_mirror {

// A Simbody system mirroring one FAST model (bodies in the compiled model's order).
class Mirror {
 public:
  // Aborts on what is not mirrored: joints other than pin, slider, ball and free, flexible bodies,
  // prescribed joints, central-body gravity. Uniform gravity becomes Force::UniformGravity.
  // Keeps a reference to the model, which must outlive the mirror.
  explicit Mirror(const dynamics::Model& model);
  ~Mirror();
  Mirror(const Mirror&) = delete;
  Mirror& operator=(const Mirror&) = delete;

  const dynamics::Model& model() const;

  // Writes FAST coordinates and speeds into the Simbody state (invalidates Position and later).
  void SetState(const dynamics::State& s);
  // Reads the Simbody state back in FAST's convention (s sized for the model).
  void GetState(dynamics::State& s) const;
  // Sets Simbody's mobility forces from loads.tau and its body forces from the node wrenches,
  // resolved with Simbody's own kinematics (realizes Position first). Call after SetState.
  void SetLoads(const dynamics::Loads& loads);
  // Simbody forward dynamics: realize(Acceleration).
  void RealizeAcceleration();
  // Marks the positions changed (as a new q would), so the next realize recomputes everything.
  void InvalidatePositions();

  // After RealizeAcceleration: Simbody's udot in FAST's convention for state s, or in its own.
  void UdotInFastConvention(const dynamics::State& s, Eigen::VectorXd& udot) const;
  void UdotSimbody(Eigen::VectorXd& udot) const;
  // FAST's udot in Simbody's convention.
  static void FastUdotToSimbody(const dynamics::Model& m, const dynamics::State& s,
                                const Eigen::VectorXd& udot_fast, Eigen::VectorXd& udot_simbody);

  // Simbody's pose of body i in ground; velocity and acceleration [angular; linear of the body
  // origin] in ground (classical, not spatial). Velocity after Velocity stage, acceleration after
  // RealizeAcceleration.
  math::Transform BodyPose(int i) const;
  math::Vec6 BodyVelocity(int i) const;
  math::Vec6 BodyAcceleration(int i) const;

  // One classical RK4 step of Simbody's own equations: realize(Acceleration) at the four stage
  // states (the first is cached from the previous step), quaternions renormalised, and a final
  // realize(Acceleration) so accelerations at the new state are available (as after FAST's Advance).
  // Loads stay as set (body forces constant in ground over the step).
  void Rk4Step(double dt);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fast::simbody_mirror
