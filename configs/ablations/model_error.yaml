# Study: a wrong model in the controller. The controller's model mass is scaled
# (the simulated robot is unchanged) while its gravity compensation ramps from
# 100 % to `end` between 0.5 s and 1.0 s; ANYmal stands on the 15 deg slope of
# Fig. 5 / Fig. 10 (friction 0.5, the QP assumes 0.45) with Fig. 5's high gains.
# F-hat_x should absorb both errors and keep the feet inside their cones.
# Run: pidexp sweep configs/ablations/model_error.yaml
name: model_error
description: "controller model mass scale x gravity compensation, standing on the 15° slope"
duration: 2.5
sim:
  friction: 0.5
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
  torso:
    stiffness: [15000, 15000, 20000, 4000, 4000, 3000]
    damping: [870, 870, 1000, 126, 126, 95]
  gravity_comp: {start: 1.0, end: 1.0, t_start: 0.5, t_end: 1.0}
expect:
  - {metric: fall, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: cone_max_measured, op: "<", value: 1.0,
     description: "every stance foot stays inside its friction cone"}
  - {metric: slip_max, op: "<", value: 0.003, description: "no stance foot slides more than 3 mm"}
sweep:
  grid:
    controller.model.mass_scale: [0.8, 0.9, 1.0, 1.1, 1.2]
    controller.gravity_comp.end: [1.0, 0.5, 0.0]
  # a run holds when every claim below holds: the standing rule (no fall, slip < 3 mm)
  # and the cone claim besides
  holds: claims
  plot: {kind: lines, x: controller.model.mass_scale, y: controller.gravity_comp.end,
         metrics: [cone_max_measured, slip_max]}
ci:
  duration: 1.0
