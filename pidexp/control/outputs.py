"""The signals the hierarchical controller logs, and the output of one tick from its parts.

Both paths (reference and fast) declare these signals and fill them once per tick
(`assemble_output` here; its compiled namesake in `pidexp.control.fast.tick`). Per-foot
signals are (4, 3) or (4,) in `pidexp.robot.FEET` order, NaN for a foot that is not in
stance; the swing task's signals are NaN without a swing foot.
"""

from __future__ import annotations

import numpy as np

from pidexp.control.interface import Signal, SignalLayout
from pidexp.model.robot import FEET

QP_STATUS = ("off", "solved", "skipped", "fallback")  # labels of the qp_status signal
TIMING = ("dynamics_us", "tasks_us", "estimate_us", "qp_build_us", "qp_solve_us", "tick_us")


def hierarchical_signals(nv: int) -> tuple[Signal, ...]:
    """The signals of `HierarchicalController` for a model with `nv` velocities."""
    nj, nf = nv - 6, len(FEET)
    return (
        Signal("tau_joints", (nj,), "Nm", "joint torques applied, tau[6:] clipped to the "
               "effort limits (pinocchio joint order)"),
        Signal("tau", (nv,), "N, Nm", "tau = tau_u + tau_c (Eq. 12); base rows ~0 (admissible)"),
        Signal("tau_u", (nv,), "N, Nm", "motion torque M_g P (J_1^T F_1 + N_1 J_2^T F_2), Eq. 15"),
        Signal("tau_c", (nv,), "N, Nm", "contact torque M_g J_c^T F_c, Eq. 12"),
        Signal("F_1", (3,), "N", "swing-foot impedance force (primary task); NaN on four feet"),
        Signal("F_2", (6,), "N, Nm", "torso impedance wrench (secondary task), world"),
        Signal("fext_hat", (6,), "N, Nm", "estimated external wrench on the torso, Eq. 21"),
        Signal("fext_hat_swing", (3,), "N", "estimated external force on the swing foot, "
               "Eq. 21; NaN on four feet"),
        Signal("eta", (nf, 3), "N", "predicted contact force with F_c = 0 per foot, world, "
               "Eq. 24"),
        Signal("contact_force", (nf, 3), "N", "predicted contact force lambda = eta - R F_c "
               "per foot, world, Eq. 24"),
        Signal("F_c", (nf, 3), "N", "commanded force of the contact QP per foot, Eq. 25"),
        Signal("slack", (nf,), "N", "cone slack of the contact QP per foot"),
        Signal("gravity_norm", (), "N, Nm", "|gravity part of the torso's h_c|"),
        Signal("qp_status", (), "", "off: no QP (constrained_space false); solved: the "
               "solver's answer, residuals within tolerance; skipped: F_c = 0 is the exact "
               "optimum, no solver called; fallback: no acceptable answer, the last F_c kept",
               labels=QP_STATUS),
        Signal("qp_primal_residual", (), "N", "largest cone-row / bound violation of the QP's "
               "answer (NaN when no solver ran)"),
        Signal("qp_dual_residual", (), "", "|H x + q + G^T z + z_box|_inf relative to its scale"),
        Signal("qp_duality_gap", (), "", "|x^T H x + q^T x + h^T z| relative to its scale"),
        Signal("qp_iterations", (), "", "iterations of the QP solver (0 when skipped)"),
        *(Signal(name, (), "us", f"wall time of the tick's {name[:-3].replace('_', ' ')}")
          for name in TIMING),
    )


def hierarchical_layout(nv: int) -> SignalLayout:
    return SignalLayout(hierarchical_signals(nv))


def assemble_output(
    layout: SignalLayout, values: np.ndarray, stance_rows: list[int], tau_u: np.ndarray,
    tau_c_map: np.ndarray, eta: np.ndarray, R: np.ndarray, F_c: np.ndarray, slack: np.ndarray,
    effort_limit: np.ndarray,
) -> None:
    """tau = tau_u + tau_c with tau_c = M_g J_c^T F_c, the predicted lambda = eta - R F_c,
    and the joint torques, written into `values` (stance_rows: FEET index of each
    stance foot, in stance order)."""
    tau_c = tau_c_map @ F_c
    tau = tau_u + tau_c
    layout.view(values, "tau_u")[:] = tau_u
    layout.view(values, "tau_c")[:] = tau_c
    layout.view(values, "tau")[:] = tau
    layout.view(values, "tau_joints")[:] = np.clip(tau[6:], -effort_limit, effort_limit)
    lam = eta - R @ F_c
    for name, per_foot in (("eta", eta), ("contact_force", lam), ("F_c", F_c)):
        view = layout.view(values, name)
        for i, row in enumerate(stance_rows):
            view[row] = per_foot[3 * i : 3 * i + 3]
    layout.view(values, "slack")[stance_rows] = slack
