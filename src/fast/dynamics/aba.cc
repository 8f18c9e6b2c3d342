// Articulated-body algorithm (Featherstone 2008, ch. 7) extended to flexible bodies: a body's modal
// coordinates are eliminated as a second, outboard "joint" before its hinge (Schur complements
// compose), so a rigid tree costs exactly the classic O(n) sweeps.
#include "fast/dynamics/multibody.h"

namespace fast::dynamics {
namespace {

using math::CrossForce;

// D^-1 x for the joint's D = S^T P S: closed-form inverse up to 3x3, Cholesky for 6x6.
template <int N>
void FactorJoint(BodyScratch& w, const Eigen::Matrix<double, N, N>& D) {
  if constexpr (N == 6) {
    w.llt6.compute(D);
  } else {
    w.Dinv.topLeftCorner<N, N>() = D.inverse();
  }
}

template <int N, typename Rhs>
Eigen::Matrix<double, N, Rhs::ColsAtCompileTime> SolveD(const BodyScratch& w, const Rhs& x) {
  if constexpr (N == 6) {
    return w.llt6.solve(x);
  } else {
    return w.Dinv.topLeftCorner<N, N>() * x;
  }
}

template <int N>
void EliminateJoint(BodyScratch& w, const double* tau, Mat6& Ia, Vec6& pa, bool need_ia) {
  const auto S = w.S.leftCols<N>();
  const Eigen::Matrix<double, 6, N> U = w.P * S;
  FactorJoint<N>(w, S.transpose() * U);
  const Eigen::Matrix<double, N, 1> uu =
      Eigen::Map<const Eigen::Matrix<double, N, 1>>(tau) - S.transpose() * w.pb;
  w.U.leftCols<N>() = U;
  w.uu.head<N>() = uu;
  if (!need_ia) return;
  const Eigen::Matrix<double, 6, N> UD = SolveD<N>(w, U.transpose()).transpose();
  Ia.noalias() = w.P - UD * U.transpose();
  pa.noalias() = w.pb + UD * uu;
  pa.noalias() += Ia * w.c;
}

// A 1-speed joint along basis vector k: U = P e_k, D = P(k, k).
void EliminateAxis(BodyScratch& w, int k, double tau, Mat6& Ia, Vec6& pa, bool need_ia) {
  const double dinv = 1.0 / w.P(k, k);
  w.U.col(0) = w.P.col(k);
  w.Dinv(0, 0) = dinv;
  const double uu = tau - w.pb[k];
  w.uu[0] = uu;
  if (!need_ia) return;
  const Vec6 UD = w.U.col(0) * dinv;
  Ia.noalias() = w.P - UD * w.U.col(0).transpose();
  pa.noalias() = w.pb + UD * uu;
  pa.noalias() += Ia * w.c;
}

void SolveAxis(BodyScratch& w, int k, const Vec6& a_in, double* udot) {
  const double ud = w.Dinv(0, 0) * (w.uu[0] - w.U.col(0).dot(a_in));
  *udot = ud;
  w.a = a_in;
  w.a[k] += ud;
}

// A free joint with S = I: U = D = P; only the root needs no articulated inertia.
void EliminateIdentity(BodyScratch& w, const double* tau, Mat6& Ia, Vec6& pa, bool need_ia) {
  w.llt6.compute(w.P);
  w.U = w.P;
  w.uu = Eigen::Map<const Vec6>(tau) - w.pb;
  if (!need_ia) return;
  Ia.setZero();  // P - P P^-1 P
  pa = w.uu + w.pb;
}

void SolveIdentity(BodyScratch& w, const Vec6& a_in, double* udot) {
  const Vec6 ud = w.llt6.solve(w.uu - w.P * a_in);
  Eigen::Map<Vec6> out(udot);
  out = ud;
  w.a = a_in + ud;
}

template <int N>
void SolveJoint(BodyScratch& w, const Vec6& a_in, double* udot) {
  const auto S = w.S.leftCols<N>();
  const Eigen::Matrix<double, N, 1> ud = SolveD<N>(w, w.uu.head<N>() - w.U.leftCols<N>().transpose() * a_in);
  Eigen::Map<Eigen::Matrix<double, N, 1>> out(udot);
  out = ud;
  w.a = a_in + S * ud;
}

}  // namespace

void ForwardDynamics(const Model& m, const State& s, const Loads& loads, Workspace& ws) {
  ForwardKinematics(m, s, ws);
  ForwardDynamicsAfterKinematics(m, s, loads, ws);
}

void ForwardDynamicsAfterKinematics(const Model& m, const State& s, const Loads& loads, Workspace& ws) {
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
    } else if (b.s_axis >= 0) {
      EliminateAxis(w, b.s_axis, tau[0], Ia, pa, need_ia);
    } else if (b.rigid_free_leaf) {
      w.uu = Eigen::Map<const Vec6>(tau) - w.pb;  // w.P is b.I_B: nothing outboard adds to it
      if (need_ia) {
        Ia.setZero();
        pa = w.uu + w.pb;
      }
    } else if (b.s_identity) {
      EliminateIdentity(w, tau, Ia, pa, need_ia);
    } else {
      switch (b.nu_joint) {
        case 1:
          EliminateJoint<1>(w, tau, Ia, pa, need_ia);
          break;
        case 2:
          EliminateJoint<2>(w, tau, Ia, pa, need_ia);
          break;
        case 3:
          EliminateJoint<3>(w, tau, Ia, pa, need_ia);
          break;
        case 6:
          EliminateJoint<6>(w, tau, Ia, pa, need_ia);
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
      w.T_PN.AddInertiaToParent(Pn, pw.P);
      pw.pb += w.T_PN.ForceToParent(pn);
      const ModalSubspace PnJ = Pn * w.J_N;
      for (Eigen::Index k = 0; k < PnJ.cols(); ++k) pw.P_re.col(k) += w.T_PN.ForceToParent(PnJ.col(k));
      pw.P_ee.noalias() += w.J_N.transpose() * PnJ;
      pw.p_e.noalias() += w.J_N.transpose() * pn;
    } else {
      w.T_PB.AddInertiaToParent(Ia, pw.P);
      pw.pb += w.T_PB.ForceToParent(pa);
    }
  }

  // Outward sweep: accelerations.
  for (int i = 0; i < n; ++i) {
    const Body& b = m.body(i);
    BodyScratch& w = ws.body[i];
    const Vec6 a_in = BiasedParentAcceleration(m, i, ws);
    double* udot = ws.udot.data() + b.u_index;
    if (b.prescribed) {
      w.a = a_in;
      for (int j = 0; j < b.nu_joint; ++j) {
        udot[j] = loads.udot_prescribed[b.u_index + j];
        w.a += w.S.col(j) * udot[j];
      }
      const Vec6 f = w.P * w.a + w.pb;
      for (int j = 0; j < b.nu_joint; ++j) ws.tau[b.u_index + j] = w.S.col(j).dot(f);
    } else if (b.s_axis >= 0) {
      SolveAxis(w, b.s_axis, a_in, udot);
    } else if (b.rigid_free_leaf) {
      const Vec6 ud = b.I_B_inv * (w.uu - b.I_B * a_in);
      Eigen::Map<Vec6> out(udot);
      out = ud;
      w.a = a_in + ud;
    } else if (b.s_identity) {
      SolveIdentity(w, a_in, udot);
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
