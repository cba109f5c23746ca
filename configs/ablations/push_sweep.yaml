# Study: a push on the torso of every magnitude and direction, with and without
# F-hat_x in the contact QP (Fig. 4's question over a polar grid).
#
# ANYmal stands on the smooth floor of Fig. 4 (friction 0.5, the QP assumes 0.45);
# a constant push acts on the base from 0.5 s to 2.0 s, then 0.5 s more without it
# (the release is where Fig. 4's estimate lags). Run: pidexp sweep configs/ablations/push_sweep.yaml
name: push_sweep
description: "push magnitude x direction x F-hat_x in the QP, flat ground"
duration: 2.5
sim:
  friction: 0.5
controller:
  mu: 0.45
disturbances:
  - {start: 0.5, duration: 1.5, force: [0.0, 0.0, 0.0], body: base}
expect:
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: cone_max_measured, op: "<", value: 1.0,
     description: "every stance foot stays inside its friction cone"}
sweep:
  grid:
    disturbances.0.force: {magnitude: [40.0, 80.0, 120.0], direction_deg: [0, 45, 90, 135, 180, 225, 270, 315]}
    controller.use_fext_hat: [true, false]
  # a run holds when it does not fall and every foot stays inside its cone (the claims
  # below), not by the standing studies' slip < 3 mm, which is no claim here
  holds: claims
  plot: {kind: polar, x: disturbances.0.force, facet: controller.use_fext_hat, metrics: [cone_max_measured]}
ci:
  duration: 1.0
