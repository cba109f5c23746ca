"""Controllers by name (`controller.kind` in the config): how the runner builds one.

`CONTROLLERS` maps a kind to a factory ``(cfg, robot) -> Controller``
(`pidexp.control.interface.Controller`). A new controller is a module with its factory
and one line here; the runner calls `build_controller` and nothing else.
"""

from __future__ import annotations

from collections.abc import Callable

from pidexp.config import ExperimentConfig
from pidexp.control.baselines.joint_pd import JointPDController, JointPDSettings
from pidexp.control.baselines.wbqp import WBQPSettings, WholeBodyQPController
from pidexp.control.baselines.wbqp_qp import WBQPWeights
from pidexp.control.contact_qp import ConeSpec
from pidexp.control.controller import ControllerSettings, HierarchicalController
from pidexp.control.dynamics import ModelErrors, perturbed_model
from pidexp.control.fast.controller import FastHierarchicalController
from pidexp.control.interface import Controller
from pidexp.control.qp_solvers import QPTolerance
from pidexp.control.tasks import ImpedanceTask
from pidexp.errors import ExperimentError
from pidexp.model.robot import PinocchioRobot


def controller_settings(cfg: ExperimentConfig) -> ControllerSettings:
    """The hierarchical controller's settings from `controller:` (and `control.dt`)."""
    c = cfg.controller
    return ControllerSettings(
        torso=ImpedanceTask("torso", c.torso.K(), c.torso.D()),
        swing=ImpedanceTask("swing", c.swing.K(), c.swing.D()),
        cone=ConeSpec(
            mu=c.mu,
            margin=c.friction_margin,
            inscribed=c.pyramid == "inscribed",
            min_normal=c.min_normal_force,
        ),
        dt=cfg.control.dt,
        epsilon=c.epsilon,
        tangential_weight=c.tangential_weight,
        slack_weight=c.slack_weight,
        use_fext_hat=c.use_fext_hat,
        constrained_space=c.constrained_space,
        consistent_nullspace=c.nullspace == "consistent",
        consistent_prediction=c.contact_prediction == "consistent",
        estimator_cutoff_hz=c.estimator.cutoff_hz,
        estimator_acceleration=c.estimator.use_acceleration,
        solver=c.solver,
        qp_tolerance=QPTolerance(),
    )


def make_controller(
    robot: PinocchioRobot, settings: ControllerSettings, model=None, fast: bool = True
) -> HierarchicalController:
    """The fast hierarchical controller, or the reference one with `fast=False`."""
    cls = FastHierarchicalController if fast else HierarchicalController
    return cls(robot, settings, model)


def build_hierarchical(cfg: ExperimentConfig, robot: PinocchioRobot) -> Controller:
    """The paper's controller; its model perturbed by `controller.model` (the simulated
    robot is not), fast or reference by `controller.fast`."""
    return make_controller(robot, controller_settings(cfg), _model(cfg, robot),
                           fast=cfg.controller.fast)


def _model(cfg: ExperimentConfig, robot: PinocchioRobot):
    """The controller's model: the robot's, perturbed by `controller.model` (None: as is)."""
    errors = ModelErrors(cfg.controller.model.mass_scale, tuple(cfg.controller.model.com_offset))
    return perturbed_model(robot, errors) if errors != ModelErrors() else None


def build_wbqp(cfg: ExperimentConfig, robot: PinocchioRobot) -> Controller:
    """The weighted whole-body QP baseline (`pidexp.control.baselines.wbqp`): the paper's
    controller's tasks, cone, estimator and solver, the weights of `controller.wbqp`."""
    h = controller_settings(cfg)
    w = cfg.controller.wbqp
    weights = WBQPWeights(swing=w.swing_weight, torso=w.torso_weight,
                          acceleration=w.acceleration_weight, force=w.force_weight,
                          torque=w.torque_weight)
    settings = WBQPSettings(
        torso=h.torso, swing=h.swing, cone=h.cone, weights=weights, dt=h.dt,
        use_fext_hat=h.use_fext_hat, estimator_cutoff_hz=h.estimator_cutoff_hz,
        estimator_acceleration=h.estimator_acceleration, solver=h.solver,
        qp_tolerance=h.qp_tolerance,
    )
    return WholeBodyQPController(robot, settings, _model(cfg, robot))


def build_joint_pd(cfg: ExperimentConfig, robot: PinocchioRobot) -> Controller:
    """The joint-space PD baseline (`pidexp.control.baselines.joint_pd`), its gains from
    the torso's and swing foot's K and D."""
    c = cfg.controller
    settings = JointPDSettings(
        torso=ImpedanceTask("torso", c.torso.K(), c.torso.D()),
        swing=ImpedanceTask("swing", c.swing.K(), c.swing.D()),
        ik_iterations=c.joint_pd.ik_iterations, ik_tolerance=c.joint_pd.ik_tolerance,
    )
    return JointPDController(robot, settings, _model(cfg, robot))


CONTROLLERS: dict[str, Callable[[ExperimentConfig, PinocchioRobot], Controller]] = {
    "hierarchical": build_hierarchical,
    "wbqp": build_wbqp,
    "joint_pd": build_joint_pd,
}


def build_controller(cfg: ExperimentConfig, robot: PinocchioRobot) -> Controller:
    """The controller `cfg.controller.kind` names."""
    kind = cfg.controller.kind
    factory = CONTROLLERS.get(kind)
    if factory is None:
        raise ExperimentError(f"controller.kind: {kind!r}: must be one of {', '.join(CONTROLLERS)}")
    return factory(cfg, robot)
