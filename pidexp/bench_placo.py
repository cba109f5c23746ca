"""placo's whole-body dynamics QP as `pidexp bench`'s peer (benchmarks/README.md).

pidexp writes a problem file (its URDF, the states and stances), runs
benchmarks/placo_peer.py with the python of a venv that has placo, and reads one JSON
object back; placo pins a pinocchio of its own, so the peer never imports pidexp.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pidexp.control.dynamics import TermsComputer
from pidexp.errors import ConfigError
from pidexp.control.interface import References
from pidexp.model.robot import FEET, _parse_foot_geometry, _urdf_text
from pidexp.orchestration.runner import Simulation

PEER_SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "placo_peer.py"
PLACO_ENV = "PIDEXP_PLACO_PYTHON"
PLACO_HINT = (f"placo peer skipped: give --placo-python PY or set {PLACO_ENV} "
              "(a venv with placo, see benchmarks/README.md)")


def check_placo_python(python: str) -> None:
    """Refuse a --placo-python that is not an executable file (before anything is timed)."""
    if not os.access(python, os.X_OK) or not Path(python).is_file():
        raise ConfigError(f"--placo-python {python!r}: not an executable Python")


def placo_urdf_text() -> str:
    """pidexp's URDF text (base inertia repaired) for placo: visuals stripped (no meshes
    to load) and a massless `<leg>_FOOT_CENTRE` link at each foot-sphere centre, the
    frames pidexp's controller uses (fixed joints: the same 18 dofs and inertias)."""
    text = _urdf_text()
    centre = " ".join(f"{c:.17g}" for c in _parse_foot_geometry(text).centre)
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    links = "".join(
        f'  <link name="{leg}_FOOT_CENTRE"/>\n'
        f'  <joint name="{leg}_FOOT_CENTRE_fixed" type="fixed">'
        f'<parent link="{leg}_FOOT"/><child link="{leg}_FOOT_CENTRE"/>'
        f'<origin xyz="{centre}" rpy="0 0 0"/></joint>\n'
        for leg in FEET
    )
    head, sep, tail = text.rpartition("</robot>")
    return head + links + sep + tail


def placo_case(sim: Simulation, q: np.ndarray, v: np.ndarray, refs: References) -> dict:
    """One case of the peer's problem file: the state and the stance of `refs`."""
    r = sim.robot.foot_radius
    terms = TermsComputer(sim.robot).compute(q, v, refs.normals, refs.gravity_scale)
    centre = {leg: terms.foot_pos[leg] + r * np.asarray(refs.normals[leg], float) for leg in FEET}
    case = {
        "q": q.tolist(),
        "v": v.tolist(),
        "contacts": [f"{leg}_FOOT_CENTRE" for leg in refs.stance],
        "torso": {"frame": "base", "pos": np.asarray(refs.torso.pos[0], float).tolist(),
                  "R": np.asarray(refs.torso.pos[1], float).tolist()},
        "swing": None,
        "frames_world": {f"{leg}_FOOT_CENTRE": centre[leg].tolist() for leg in FEET},
        "mass": sim.robot.total_mass,
    }
    if refs.swing_leg is not None and refs.swing is not None:
        leg = refs.swing_leg
        target = np.asarray(refs.swing.pos, float) + r * np.asarray(refs.normals[leg], float)
        case["swing"] = {"frame": f"{leg}_FOOT_CENTRE", "pos": target.tolist()}
    return case


def run_placo(python: str, cases: dict, ticks: int, mu: float, dt: float,
              timeout: float = 600.0) -> dict:
    """Run benchmarks/placo_peer.py with `python` on `cases`; its JSON, or {"error": ...}."""
    if not PEER_SCRIPT.is_file():
        return {"error": f"{PEER_SCRIPT} not found (it is in a source checkout of pidexp)"}
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / "anymal_pidexp.urdf"
        urdf.write_text(placo_urdf_text())
        problem = Path(tmp) / "problem.json"
        problem.write_text(json.dumps(
            {"urdf": str(urdf), "ticks": ticks, "mu": mu, "dt": dt, "cases": cases}
        ))
        try:
            proc = subprocess.run([python, str(PEER_SCRIPT), str(problem)], capture_output=True,
                                  text=True, timeout=timeout, env=_peer_env())
        except (OSError, subprocess.TimeoutExpired) as exc:
            return {"error": f"{python}: {' '.join(str(exc).split())}"}
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"error": f"{python} {PEER_SCRIPT.name} exited {proc.returncode}: {last}"}
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return {"error": f"{PEER_SCRIPT.name} printed no JSON object"}


def _peer_env() -> dict:
    """The environment without this interpreter's module path (the peer has its own
    pinocchio)."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}


PLACO_STANCES = ("four_feet", "three_feet_swing")


def _placo_summary(python: str, peer: dict) -> dict:
    """The peer's versions and, per case, the check that its problem is the one claimed."""
    if "error" in peer:
        return {"python": python, "error": peer["error"]}
    return {
        "python": python,
        "placo_version": peer["placo_version"],
        "pinocchio_version": peer["pinocchio_version"],
        "ticks": peer["ticks"],
        "cases": {
            name: {k: r[k] for k in ("median_us", "p90_us", "parts", "success", "contacts",
                                     "swing_task", "weight_carried", "newton_residual_N",
                                     "contact_force_N", "weight_N", "frame_error_m", "mass_kg",
                                     "tau_base_max_abs")}
            for name, r in peer["cases"].items()
        },
    }
