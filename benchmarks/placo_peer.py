"""placo's whole-body dynamics QP on pidexp's model and stances: time per control tick.

Run by the python of a venv that has placo (placo pins its own pinocchio, so this
script never imports pidexp); `pidexp bench --placo-python PY` writes the problem
file and runs it:

    PY benchmarks/placo_peer.py PROBLEM.json

PROBLEM.json (written by pidexp.bench_placo.run_placo):
    urdf: path of the URDF pidexp's model is built from (base inertia repaired,
          visuals stripped, a massless <leg>_FOOT_CENTRE link at each foot-sphere centre)
    ticks, dt, mu
    cases: {name: {q, v (pinocchio order, free-flyer first), contacts: [frame, ...],
                   torso: {frame, pos (3), R (3x3)}, swing: null | {frame, pos (3)},
                   frames_world: {frame: pos (3)} (optional, pidexp's frame positions)}}

Prints one JSON object: placo and pinocchio versions, ticks, and for each case the
median / p90 of one tick (set q and v, update_kinematics, solve for the torques),
the parts' medians, the QP's success, the sum of the contact forces (world) against
the robot's weight (and Newton's law with the solved CoM acceleration), the distance of
placo's foot frames from pidexp's (`frames_world`, optional), and the joint torques.
"""

from __future__ import annotations

import json
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio
import placo

GRAVITY = 9.81


def _pose(pos, R) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(pos, dtype=float)
    return T


def build(urdf_text: str, case: dict, dt: float, mu: float):
    """One DynamicsSolver for one case: point contacts with friction cones, a torso
    frame task (position + orientation), a swing-foot position task if the case has one."""
    robot = placo.RobotWrapper("", placo.Flags.ignore_collisions, urdf_text)
    q, v = np.asarray(case["q"], dtype=float), np.asarray(case["v"], dtype=float)
    if robot.model.nq != q.size or robot.model.nv != v.size:
        raise SystemExit(f"placo model nq/nv {robot.model.nq}/{robot.model.nv} "
                         f"!= state {q.size}/{v.size}")
    robot.state.q, robot.state.qd = q, v
    robot.update_kinematics()
    solver = placo.DynamicsSolver(robot)
    solver.dt = dt
    torso = case["torso"]
    torso_task = solver.add_frame_task(torso["frame"], _pose(torso["pos"], torso["R"]))
    torso_task.configure("torso", "soft", 1.0, 1.0)  # pidexp: the secondary task
    for frame in case["contacts"]:
        # a stance foot holds where it is (pidexp: J_c vdot = -Jdot_c v, a hard constraint)
        target = robot.get_T_world_frame(frame)[:3, 3].copy()
        foot_task = solver.add_position_task(frame, target)
        foot_task.configure(f"contact_{frame}", "hard", 1.0)
        contact = solver.add_unilateral_point_contact(foot_task)
        contact.mu = mu
    if case.get("swing"):
        swing = case["swing"]
        swing_task = solver.add_position_task(swing["frame"], np.asarray(swing["pos"], dtype=float))
        swing_task.configure("swing", "hard", 1.0)  # pidexp: the primary task
    return robot, solver, q, v


def run_case(urdf_text: str, case: dict, ticks: int, dt: float, mu: float) -> dict:
    robot, solver, q, v = build(urdf_text, case, dt, mu)
    result = solver.solve(False)  # warm-up: the problem's first setup
    total, kin, solve = [], [], []
    for _ in range(ticks):
        t0 = time.perf_counter()
        robot.state.q, robot.state.qd = q, v
        robot.update_kinematics()
        t1 = time.perf_counter()
        result = solver.solve(False)  # False: the state is not integrated
        t2 = time.perf_counter()
        total.append((t2 - t0) * 1e6)
        kin.append((t1 - t0) * 1e6)
        solve.append((t2 - t1) * 1e6)
    frame_error = max(
        (float(np.linalg.norm(robot.get_T_world_frame(frame)[:3, 3] - np.asarray(pos)))
         for frame, pos in case.get("frames_world", {}).items()),
        default=float("nan"),
    )
    force = np.zeros(3)
    for i in range(solver.count_contacts()):
        force += np.asarray(solver.get_contact(i).wrench, dtype=float)[:3]
    mass = float(robot.total_mass())
    # Newton for the whole robot: sum of contact forces = m (a_com - g), a_com from the
    # solved qdd (placo's own CoM Jacobian and its time variation).
    qdd = np.asarray(result.qdd, dtype=float)
    a_com = robot.com_jacobian() @ qdd + robot.com_jacobian_time_variation() @ v
    newton = force - mass * (a_com - np.array([0.0, 0.0, -GRAVITY]))
    return {
        "median_us": float(np.median(total)),
        "p90_us": float(np.percentile(total, 90)),
        "parts": {"kinematics_us": float(np.median(kin)), "solve_us": float(np.median(solve))},
        "success": bool(result.success),
        "contacts": len(case["contacts"]),
        "swing_task": bool(case.get("swing")),
        "contact_force_N": force.tolist(),
        "mass_kg": mass,
        "frame_error_m": frame_error,
        "weight_N": mass * GRAVITY,
        "weight_carried": float(force[2] / (mass * GRAVITY)),
        "newton_residual_N": float(np.linalg.norm(newton)),
        "base_qdd": qdd[:6].tolist(),
        "tau_joints": np.asarray(result.tau, dtype=float)[6:].tolist(),
        "tau_base_max_abs": float(np.max(np.abs(np.asarray(result.tau, dtype=float)[:6]))),
    }


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: placo_peer.py PROBLEM.json", file=sys.stderr)
        return 2
    problem = json.loads(Path(argv[1]).read_text())
    urdf_text = Path(problem["urdf"]).read_text()
    ticks, dt, mu = int(problem["ticks"]), float(problem["dt"]), float(problem["mu"])
    out = {
        "placo_version": metadata.version("placo"),
        "pinocchio_version": pinocchio.__version__,
        "python": sys.version.split()[0],
        "ticks": ticks,
        "cases": {name: run_case(urdf_text, case, ticks, dt, mu)
                  for name, case in problem["cases"].items()},
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
