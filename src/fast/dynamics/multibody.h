// State, loads and workspace of a multibody model, and the algorithms over them (free functions over
// model, state and workspace, as in Pinocchio). Nothing here allocates after the workspace is made.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <vector>

#include "fast/dynamics/model.h"

namespace fast::dynamics {

// Most modes one flexible body may carry (bounds stack buffers in the step loop).
inline constexpr int kMaxModes = 64;
using ModalSubspace = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxModes>;

// Everything that changes: generalised coordinates and speeds (layout in model.h).
struct State {
  Eigen::VectorXd q;
  Eigen::VectorXd u;
  static State Zero(const Model& m) { return {m.ZeroQ(), Eigen::VectorXd::Zero(m.nu())}; }
};

enum class Frame { kNode, kBody, kInertial };

// Applied loads. Node wrenches are [torque; force] acting at the node's origin, with axes of the
// named frame; the three accumulators add.
struct Loads {
  Eigen::VectorXd tau;              // nu: generalised forces on free joint and modal coordinates
  Eigen::VectorXd udot_prescribed;  // nu: accelerations of prescribed joints (others ignored)
  std::vector<Vec6> wrench_N, wrench_B, wrench_W;  // write through AddNodeWrench
  bool has_node_wrenches = false;                  // set by AddNodeWrench, reset by Clear

  explicit Loads(const Model& m);
  Loads() = default;
  void Clear();
  void AddNodeWrench(int node, Frame frame, const Vec3& force, const Vec3& torque);
  bool operator==(const Loads& o) const;
};

// Scratch per body; sized once, reused by every call.
struct BodyScratch {
  Transform T_PB;                 // this body in its parent body frame (inertial frame for the root)
  Transform T_WB;                 // this body in the inertial frame
  Transform T_PN;                 // the inboard node (joint F frame) in the parent body frame, deformed
  Transform T_NB;                 // this body in the inboard node frame
  Eigen::Matrix<double, 6, 6> S;  // motion subspace in body axes (first nu_joint columns)
  Vec6 V, c, a;  // velocity, bias acceleration, acceleration (body axes, about the body origin)
  Vec6 f_ext;    // applied wrench incl. gravity (body axes, about the origin)
  // Articulated-body quantities.
  Mat6 P;
  Vec6 pb;
  Eigen::Matrix<double, 6, 6> U, Dinv;           // Dinv: joints of up to 3 speeds
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt6;  // 6-speed joints
  Vec6 uu;
  // Flexible parent node: node-frame modal subspace (6 x nm_parent); flexible body: modal blocks.
  Eigen::MatrixXd J_N;
  Eigen::MatrixXd P_re, P_ee, Gt, tmp6m;  // Gt = P_ee^-1 P_re^T
  Eigen::VectorXd p_e, q_ext, eta_dd;
  Eigen::LLT<Eigen::MatrixXd> llt;
};

struct Workspace {
  explicit Workspace(const Model& m);
  std::vector<BodyScratch> body;
  Eigen::VectorXd udot;             // nu
  Eigen::VectorXd qdot;             // nq
  Eigen::VectorXd tau;              // nu: inverse dynamics output, and the forces of prescribed joints
  std::vector<Vec6> node_wrench_N;  // total applied wrench per node, node axes
  bool has_accelerations = false;
};

// Poses, velocities, motion subspaces and bias accelerations of every body.
void ForwardKinematics(const Model& m, const State& s, Workspace& ws);
// Applied wrenches per body (gravity and node loads) and modal forces, after ForwardKinematics.
void ApplyLoads(const Model& m, const State& s, const Loads& loads, Workspace& ws);
// qdot from u (quaternion rates for ball and free joints), into ws.qdot.
void CoordinateRates(const Model& m, const State& s, Workspace& ws);
// Articulated-body forward dynamics, O(n): ws.udot (and ws.tau for prescribed joints). Calls
// ForwardKinematics and ApplyLoads first. loads.tau acts on the free joint and modal coordinates.
void ForwardDynamics(const Model& m, const State& s, const Loads& loads, Workspace& ws);
// The same when ForwardKinematics(m, s, ws) has already run for this state (saves recomputing it).
void ForwardDynamicsAfterKinematics(const Model& m, const State& s, const Loads& loads, Workspace& ws);
// Recursive Newton-Euler inverse dynamics: the generalised forces tau that, applied with the node
// wrenches and gravity of `loads` (loads.tau is ignored), give udot. Into ws.tau.
void InverseDynamics(const Model& m, const State& s, const Loads& loads, const Eigen::VectorXd& udot,
                     Workspace& ws);
// Joint-space mass matrix M(q) (nu x nu), such that M udot + bias = tau. Allocates its result.
Eigen::MatrixXd MassMatrix(const Model& m, const State& s, Workspace& ws);
// Renormalises the quaternions of ball and free joints in q.
void NormalizeQuaternions(const Model& m, Eigen::Ref<Eigen::VectorXd> q);

// The parent's acceleration carried into body i's axes (through a flexible node's modes where it hangs
// on one) plus its bias acceleration: the part of its acceleration that its own speeds do not set.
// Used by the outward sweeps of ForwardDynamics and InverseDynamics.
inline Vec6 BiasedParentAcceleration(const Model& m, int i, const Workspace& ws) {
  const Body& b = m.body(i);
  const BodyScratch& w = ws.body[i];
  if (b.parent < 0) return w.c;
  const BodyScratch& pw = ws.body[b.parent];
  if (m.node(b.parent_node).flexible) {
    Vec6 a_N = w.T_PN.MotionToChild(pw.a);
    a_N.noalias() += w.J_N * pw.eta_dd;
    return w.c + w.T_NB.MotionToChild(a_N);
  }
  return w.c + w.T_PB.MotionToChild(pw.a);
}

// ---- Node queries (after ForwardKinematics; accelerations after ForwardDynamics) ----
// Pose of a node in the inertial frame (deformed, for flexible bodies).
Transform NodePose(const Model& m, const Workspace& ws, const State& s, int node);
// Node angular velocity and velocity of its origin, expressed in `frame`.
Vec3 NodeAngularVelocity(const Model& m, const Workspace& ws, const State& s, int node, Frame frame);
Vec3 NodeVelocity(const Model& m, const Workspace& ws, const State& s, int node, Frame frame);
// Inertial angular acceleration and (classical) acceleration of the node origin, expressed in `frame`.
Vec3 NodeAngularAcceleration(const Model& m, const Workspace& ws, const State& s, int node, Frame frame);
Vec3 NodeAcceleration(const Model& m, const Workspace& ws, const State& s, int node, Frame frame);

// ---- Conserved quantities (after ForwardKinematics) ----
double KineticEnergy(const Model& m, const State& s, const Workspace& ws);
// Gravity (of the environment) plus modal strain energy.
double PotentialEnergy(const Model& m, const State& s, const Workspace& ws);
// Spatial momentum about the inertial origin, inertial axes: [angular; linear].
Vec6 Momentum(const Model& m, const State& s, const Workspace& ws);

}  // namespace fast::dynamics
