"""Baseline controllers behind the same `pidexp.control.interface.Controller` as the
paper's, selected by `controller.kind` (docs/BASELINES.md):

- `wbqp`: a weighted whole-body QP over joint accelerations, contact forces and torques
  (the formulation of TSID and placo);
- `joint_pd`: joint-space PD with gravity compensation, joint targets by inverse
  kinematics (a position-controlled quadruped);
- `gains`: the one gain rule that gives both the closed-loop stiffness and damping of
  the paper's controller in the same config.
"""
