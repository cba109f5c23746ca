"""Controllers by name (`controller.kind` in the config): how the runner builds one.

`CONTROLLERS` maps a kind to a factory ``(cfg, robot) -> Controller``
(`pidexp.control.interface.Controller`). A new controller is a module with its factory
and one line here; the runner calls `build_controller` and nothing else.
"""

from __future__ import annotations

from collections.abc import Callable

from pidexp.config import ExperimentConfig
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
    errors = ModelErrors(cfg.controller.model.mass_scale, tuple(cfg.controller.model.com_offset))
    model = perturbed_model(robot, errors) if errors != ModelErrors() else None
    return make_controller(robot, controller_settings(cfg), model, fast=cfg.controller.fast)


CONTROLLERS: dict[str, Callable[[ExperimentConfig, PinocchioRobot], Controller]] = {
    "hierarchical": build_hierarchical,
}


def build_controller(cfg: ExperimentConfig, robot: PinocchioRobot) -> Controller:
    """The controller `cfg.controller.kind` names."""
    kind = cfg.controller.kind
    factory = CONTROLLERS.get(kind)
    if factory is None:
        raise ExperimentError(f"controller.kind: {kind!r}: must be one of {', '.join(CONTROLLERS)}")
    return factory(cfg, robot)
