# Comparison study: the hierarchy, the paper's controller and the two baselines
# (docs/BASELINES.md). Fig. 7's swing foot held in the air while the torso is pushed:
# the swing foot's error against the torso's deflection per controller. The paper's
# controller acts on the torso only in the null space of the swing-foot task (a strict
# hierarchy); wbqp weights the swing foot 1000 times the torso in one cost; joint_pd
# holds the foot with its leg's joints, its target placed from the torso's measured pose.
#
# Fixed as Fig. 7 (configs/fig07_hierarchical_push.yaml): flat ground (friction 0.8,
# QP mu 0.6), RF raised 10 cm and 5 cm forward during t = 1-2 s while the torso moves
# over the LF-LH-RH triangle, a step push on the base origin of 0.5 s from t = 2.5 s,
# along (1, 1, 0) as Fig. 7's (30, 30, 0) N; the magnitude is the grid. The variants:
# F-hat in the QP or not (one run for joint_pd). Run:
# pidexp sweep configs/ablations/compare_hierarchy.yaml --workers 2
name: compare_hierarchy
description: "the hierarchy: swing-foot error vs torso deflection under a torso push, per controller"
duration: 4.0
stance:
  swing_leg: RF
  swing_lift: [0.05, 0.0, 0.10]
  swing_start: 1.0
  swing_time: 1.0
disturbances:
  - {start: 2.5, duration: 0.5, force: [0.0, 0.0, 0.0], body: base}
variants:
  with_fx: {controller: {use_fext_hat: true}}
  without_fx: {controller: {use_fext_hat: false}}
expect:
  - {metric: swing_dev_max_push, variant: with_fx, op: "<", value: 0.005,
     description: "the swing foot keeps tracking its target during the push (within 5 mm)"}
  - {metric: fall, variant: with_fx, op: "==", value: 0, description: "the robot keeps standing"}
  - {metric: swing_dev_max_push, variant: without_fx, op: "<", value: 0.005,
     description: "the swing foot keeps tracking its target during the push (within 5 mm)"}
  - {metric: fall, variant: without_fx, op: "==", value: 0, description: "the robot keeps standing"}
sweep:
  grid:
    disturbances.0.force: {magnitude: [10.0, 20.0, 30.0, 42.4, 50.0, 60.0], direction_deg: [45]}
    controller.kind: [hierarchical, wbqp, joint_pd]
  # a run holds when every claim below holds (the swing foot within 5 mm, no fall): the
  # standing studies' slip < 3 mm is no claim of this study
  holds: claims
  plot: {kind: pairs, x: disturbances.0.force, facet: controller.kind,
         metrics: [torso_dev_max_push, swing_dev_max_push]}
ci:
  duration: 2.7  # the push starts at 2.5 s
