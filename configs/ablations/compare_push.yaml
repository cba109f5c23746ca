# Comparison study: push recovery of the paper's controller and the two baselines
# (docs/BASELINES.md). Fig. 4's scenario over push magnitude x direction x controller.
#
# Fixed as Fig. 4 (configs/fig04_push.yaml): ANYmal stands on the smooth floor
# (friction 0.5), every QP assumes mu = 0.45 (10 % below the floor's: Fig. 4's
# margin), a step push on the base origin, horizontal, of 1 s (from t = 0.5 s), then
# 1 s without it (the release is where an estimate lags). The variants are Fig. 4's:
# F-hat_x in the QP or not (for joint_pd they are one run: it has no QP).
# A run holds when it completes, the robot does not fall and no stance foot slides
# 3 mm or more. Run: pidexp sweep configs/ablations/compare_push.yaml --workers 2
name: compare_push
description: "push recovery: magnitude x direction x controller (paper, wbqp, joint_pd), Fig. 4's floor"
duration: 2.5
sim:
  friction: 0.5
controller:
  mu: 0.45
disturbances:
  - {start: 0.5, duration: 1.0, force: [0.0, 0.0, 0.0], body: base}
variants:
  with_fx: {controller: {use_fext_hat: true}}
  without_fx: {controller: {use_fext_hat: false}}
expect:
  - {metric: fall, variant: with_fx, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: slip_max, variant: with_fx, op: "<", value: 0.003, description: "no stance foot slides 3 mm"}
  - {metric: fall, variant: without_fx, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: slip_max, variant: without_fx, op: "<", value: 0.003, description: "no stance foot slides 3 mm"}
sweep:
  grid:
    disturbances.0.force:
      magnitude: [20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0]
      direction_deg: [0, 45, 90, 135, 180, 225, 270, 315]
    controller.kind: [hierarchical, wbqp, joint_pd]
  plot: {kind: held_polar, x: disturbances.0.force, facet: controller.kind,
         metrics: [cone_max_measured]}
ci:
  duration: 1.0
