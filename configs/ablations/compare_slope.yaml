# Comparison study: standing on a slope, the paper's controller and the two baselines
# (docs/BASELINES.md). Fig. 10's stance over slope angle x floor friction x controller.
#
# Fixed as Fig. 10 (configs/fig10_slope_stand.yaml): the robot stands parallel to a
# plane tilted about y (it faces uphill), holds its initial pose with the default
# impedance, nothing pushes it; every QP assumes mu = 0.45 (Fig. 10's value, whatever
# the floor: below 0.5 the QP is over-confident, above it cautious). Holding a body on
# a slope of angle a needs |f_t| / f_n >= tan(a) on average (0.27 at 15 deg, 0.47 at 25).
# A run holds when it completes, the robot does not fall and no stance foot slides
# 3 mm or more. Run: pidexp sweep configs/ablations/compare_slope.yaml --workers 2
name: compare_slope
description: "standing on a slope: slope angle x floor friction x controller (paper, wbqp, joint_pd)"
duration: 3.0
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
expect:
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: slip_max, op: "<", value: 0.003, description: "no stance foot slides 3 mm"}
sweep:
  grid:
    terrain.slope_deg: [0.0, 5.0, 10.0, 15.0, 20.0, 25.0]
    sim.friction: [0.3, 0.5, 0.8]
    controller.kind: [hierarchical, wbqp, joint_pd]
  plot: {kind: region, x: terrain.slope_deg, y: sim.friction, facet: controller.kind,
         metrics: [cone_max_measured]}
ci:
  duration: 1.0
