# Study: where does the robot hold? Slope angle x ground friction x the
# constrained-space controller (tau_c) on / off (Fig. 10's question over a grid).
# The QP keeps assuming mu = 0.45 whatever the ground: below it the QP is
# over-confident, above it cautious. Holding on a slope of angle a needs
# |f_t| / f_n >= tan(a) on average (0.18 at 10 deg, 0.36 at 20, 0.58 at 30).
# Run: pidexp sweep configs/ablations/slope_friction.yaml
name: slope_friction
description: "slope angle x friction x constrained-space control: where the robot holds"
duration: 2.0
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
expect:
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: slip_max, op: "<", value: 0.003, description: "no stance foot slides more than 3 mm"}
sweep:
  grid:
    terrain.slope_deg: [0.0, 10.0, 20.0, 30.0]
    sim.friction: [0.3, 0.5, 0.8]
    controller.constrained_space: [true, false]
  plot: {kind: region, x: terrain.slope_deg, y: sim.friction, facet: controller.constrained_space,
         metrics: [cone_max_measured]}
ci:
  duration: 1.0
