# Study: where does the robot hold? Slope angle x ground friction x the
# constrained-space controller (tau_c) on / off (Fig. 10's question over a grid).
# Holding on a slope of angle a needs |f_t| / f_n >= tan(a) on average (0.18 at 10 deg,
# 0.36 at 20, 0.58 at 30).
#
# The QP's mu is 0.9 x the floor's friction at every grid point (the 10 % margin of the
# figures). Until this study kept mu = 0.45 whatever the floor, and on the 10 deg slope
# with friction 0.3 the robot fell within 0.86 s although the average need is 0.18: the
# torque-minimal contact forces put most of the slope's tangential load on the downhill
# (hind) feet, |f_t| / f_n = 0.35 there from the first tick (0.78 of the QP's 0.45, so
# the QP saw no reason to act) but above the floor's 0.3, so the hind feet slid at once.
# With mu = 0.27 the QP holds them at 0.24 and the robot stands (slip < 0.001 mm).
# Run: pidexp sweep configs/ablations/slope_friction.yaml --workers 2
name: slope_friction
description: "slope x friction x tau_c on / off (QP mu = 0.9 x friction): where the robot holds"
duration: 2.0
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu_fraction: 0.9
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
