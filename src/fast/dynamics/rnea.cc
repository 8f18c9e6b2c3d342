// Recursive Newton-Euler inverse dynamics and the joint-space mass matrix, over the same kinematics
// (and the same flexible-body modal coupling) as the articulated-body algorithm.
#include "fast/dynamics/multibody.h"

namespace fast::dynamics {
namespace {

using math::CrossForce;

// Uses ws kinematics and f_ext/q_ext; writes ws.tau. `elastic` adds the modal stiffness and damping.
// Body wrenches accumulate in BodyScratch::pb and modal forces in p_e.
void RneaPasses(const Model& m, const State& s, const Eigen::VectorXd& udot, Workspace& ws, bool elastic) {
  const int n = m.num_bodies();
  for (int i = 0; i < n; ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    Vec6 a = BiasedParentAcceleration(m, i, ws);
    for (int j = 0; j < b.nu_joint; ++j) a += w.S.col(j) * udot[b.u_index + j];
    w.a = a;
    Vec6 h = b.I_B * w.V;
    Vec6 f = b.I_B * a;
    if (b.n_modes) {
      const auto etad = s.u.segment(b.u_modes, b.n_modes);
      w.eta_dd = udot.segment(b.u_modes, b.n_modes);
      h.noalias() += b.L * etad;
      f.noalias() += b.L * w.eta_dd;
      w.p_e.noalias() = b.L.transpose() * a;
      w.p_e.noalias() += b.Mee * w.eta_dd;
      w.p_e -= w.q_ext;
      if (elastic) {
        w.p_e.noalias() += b.K * s.q.segment(b.q_modes, b.n_modes);
        w.p_e.noalias() += b.D * etad;
      }
    }
    w.pb = f + CrossForce(w.V, h) - w.f_ext;
  }
  for (int i = n - 1; i >= 0; --i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    for (int j = 0; j < b.nu_joint; ++j) ws.tau[b.u_index + j] = w.S.col(j).dot(w.pb);
    if (b.n_modes) ws.tau.segment(b.u_modes, b.n_modes) = w.p_e;
    if (b.parent < 0) continue;
    BodyScratch& pw = ws.body[b.parent];
    if (m.node(b.parent_node).flexible) {
      const Vec6 fn = w.T_NB.ForceToParent(w.pb);
      pw.pb += w.T_PN.ForceToParent(fn);
      pw.p_e.noalias() += w.J_N.transpose() * fn;
    } else {
      pw.pb += w.T_PB.ForceToParent(w.pb);
    }
  }
}

}  // namespace

void InverseDynamics(const Model& m, const State& s, const Loads& loads, const Eigen::VectorXd& udot,
                     Workspace& ws) {
  ForwardKinematics(m, s, ws);
  ApplyLoads(m, s, loads, ws);
  RneaPasses(m, s, udot, ws, true);
}

Eigen::MatrixXd MassMatrix(const Model& m, const State& s, Workspace& ws) {
  State s0{s.q, Eigen::VectorXd::Zero(m.nu())};
  ForwardKinematics(m, s0, ws);
  for (BodyScratch& w : ws.body) {
    w.f_ext.setZero();
    if (w.q_ext.size()) w.q_ext.setZero();
  }
  Eigen::MatrixXd M(m.nu(), m.nu());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(m.nu());
  for (int j = 0; j < m.nu(); ++j) {
    e[j] = 1.0;
    RneaPasses(m, s0, e, ws, false);
    M.col(j) = ws.tau;
    e[j] = 0.0;
  }
  return 0.5 * (M + M.transpose());
}

}  // namespace fast::dynamics
