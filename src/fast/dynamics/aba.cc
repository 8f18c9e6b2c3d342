// Articulated-body algorithm (Featherstone 2008, ch. 7) extended to flexible bodies: a body's modal
// coordinates are eliminated as a second, outboard "joint" before its hinge (Schur complements
// compose), so a rigid tree costs exactly the classic O(n) sweeps.
#include "fast/dynamics/multibody.h"

namespace fast::dynamics {
namespace {

using math::CrossForce;

template <int N>
void EliminateJoint(const Body& b, BodyScratch& w, const double* tau, Mat6& Ia, Vec6& pa, bool need_ia) {
  const auto S = w.S.leftCols<N>();
  const Eigen::Matrix<double, 6, N> U = w.P * S;
  const Eigen::Matrix<double, N, N> D = S.transpose() * U;
  const Eigen::Matrix<double, N, N> Dinv = D.inverse();
  Eigen::Matrix<double, N, 1> uu = Eigen::Map<const Eigen::Matrix<double, N, 1>>(tau) - S.transpose() * w.pb;
  w.U.leftCols<N>() = U;
  w.Dinv.topLeftCorner<N, N>() = Dinv;
  w.uu.head<N>() = uu;
  if (!need_ia) return;
  const Eigen::Matrix<double, 6, N> UD = U * Dinv;
  Ia = w.P;
  Ia.noalias() -= UD * U.transpose();
  pa = w.pb + Ia * w.c + UD * uu;
  (void)b;
}

template <int N>
void SolveJoint(BodyScratch& w, const Vec6& a_in, double* udot) {
  const auto S = w.S.leftCols<N>();
  const Eigen::Matrix<double, N, 1> ud =
      w.Dinv.topLeftCorner<N, N>() * (w.uu.head<N>() - w.U.leftCols<N>().transpose() * a_in);
  Eigen::Map<Eigen::Matrix<double, N, 1>> out(udot);
  out = ud;
  w.a = a_in + S * ud;
}

}  // namespace

void ForwardDynamics(const Model& m, const State& s, const Loads& loads, Workspace& ws) {
  ForwardKinematics(m, s, ws);
  ApplyLoads(m, s, loads, ws);
  const int n = m.num_bodies();

  // Rigid-body inertia and bias force of every body (children add to these below).
  for (int i = 0; i < n; ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    w.P = b.I_B;
    Vec6 h = b.I_B * w.V;
    if (b.n_modes) {
      const auto eta = s.q.segment(b.q_modes, b.n_modes);
      const auto etad = s.u.segment(b.u_modes, b.n_modes);
      h.noalias() += b.L * etad;
      w.P_re = b.L;
      w.P_ee = b.Mee;
      w.p_e.noalias() = b.K * eta;
      w.p_e.noalias() += b.D * etad;
      w.p_e -= w.q_ext + loads.tau.segment(b.u_modes, b.n_modes);
    }
    w.pb = CrossForce(w.V, h) - w.f_ext;
  }

  // Inward sweep: articulated inertias and bias forces.
  Mat6 Ia;
  Vec6 pa;
  for (int i = n - 1; i >= 0; --i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    if (b.n_modes) {
      // Eliminate the modes: P' = P - P_re P_ee^-1 P_re^T, p' = p - P_re P_ee^-1 p_e.
      w.llt.compute(w.P_ee);
      w.Gt = w.P_re.transpose();
      w.llt.solveInPlace(w.Gt);
      w.P.noalias() -= w.P_re * w.Gt;
      w.pb.noalias() -= w.Gt.transpose() * w.p_e;
    }
    const bool need_ia = b.parent >= 0;
    const double* tau = loads.tau.data() + b.u_index;
    if (b.prescribed) {
      Ia = w.P;
      Vec6 acc = w.c;
      for (int j = 0; j < b.nu_joint; ++j) acc += w.S.col(j) * loads.udot_prescribed[b.u_index + j];
      pa = w.pb + w.P * acc;
    } else {
      switch (b.nu_joint) {
        case 1:
          EliminateJoint<1>(b, w, tau, Ia, pa, need_ia);
          break;
        case 2:
          EliminateJoint<2>(b, w, tau, Ia, pa, need_ia);
          break;
        case 3:
          EliminateJoint<3>(b, w, tau, Ia, pa, need_ia);
          break;
        case 6:
          EliminateJoint<6>(b, w, tau, Ia, pa, need_ia);
          break;
        default:
          FAST_CHECK(false, "unsupported joint dimension");
      }
    }
    if (!need_ia) continue;
    BodyScratch& pw = ws.body[b.parent];
    if (m.node(b.parent_node).flexible) {
      const Mat6 Pn = w.T_NB.InertiaToParent(Ia);
      const Vec6 pn = w.T_NB.ForceToParent(pa);
      pw.P += w.T_PN.InertiaToParent(Pn);
      pw.pb += w.T_PN.ForceToParent(pn);
      const ModalSubspace PnJ = Pn * w.J_N;
      for (Eigen::Index k = 0; k < PnJ.cols(); ++k) pw.P_re.col(k) += w.T_PN.ForceToParent(PnJ.col(k));
      pw.P_ee.noalias() += w.J_N.transpose() * PnJ;
      pw.p_e.noalias() += w.J_N.transpose() * pn;
    } else {
      pw.P += w.T_PB.InertiaToParent(Ia);
      pw.pb += w.T_PB.ForceToParent(pa);
    }
  }

  // Outward sweep: accelerations.
  for (int i = 0; i < n; ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    Vec6 a_in = w.c;
    if (b.parent >= 0) {
      const BodyScratch& pw = ws.body[b.parent];
      if (m.node(b.parent_node).flexible) {
        Vec6 a_N = w.T_PN.MotionToChild(pw.a);
        a_N.noalias() += w.J_N * pw.eta_dd;
        a_in += w.T_NB.MotionToChild(a_N);
      } else {
        a_in += w.T_PB.MotionToChild(pw.a);
      }
    }
    double* udot = ws.udot.data() + b.u_index;
    if (b.prescribed) {
      w.a = a_in;
      for (int j = 0; j < b.nu_joint; ++j) {
        udot[j] = loads.udot_prescribed[b.u_index + j];
        w.a += w.S.col(j) * udot[j];
      }
      const Vec6 f = w.P * w.a + w.pb;
      for (int j = 0; j < b.nu_joint; ++j) ws.tau[b.u_index + j] = w.S.col(j).dot(f);
    } else {
      switch (b.nu_joint) {
        case 1:
          SolveJoint<1>(w, a_in, udot);
          break;
        case 2:
          SolveJoint<2>(w, a_in, udot);
          break;
        case 3:
          SolveJoint<3>(w, a_in, udot);
          break;
        case 6:
          SolveJoint<6>(w, a_in, udot);
          break;
        default:
          break;
      }
    }
    if (b.n_modes) {
      w.eta_dd = -w.p_e;
      w.eta_dd.noalias() -= w.P_re.transpose() * w.a;
      w.llt.solveInPlace(w.eta_dd);
      ws.udot.segment(b.u_modes, b.n_modes) = w.eta_dd;
    }
  }
  ws.has_accelerations = true;
}

}  // namespace fast::dynamics
