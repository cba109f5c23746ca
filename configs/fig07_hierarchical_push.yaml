# Fig. 7 of Xin et al. (ICRA 2018): the hierarchy. Three feet stand; the fourth
# is raised and held at a desired position (primary task, swing-foot impedance)
# while the torso tracks a centre-of-mass trajectory over the support triangle
# (secondary task, in the null space of the primary one); the torso is pushed
# around t = 2.5 s.
#
# Scenario (the paper gives no numbers; these are our choices):
# - Flat ground, friction 0.8 (default), QP mu = 0.6 (default).
# - RF is the swing leg. From t = 0 to 1 s the torso shifts to the centroid of
#   the LF-LH-RH support triangle (minimum jerk); from t = 1 s to 2 s RF lifts
#   10 cm and moves 5 cm forward (minimum jerk), then holds.
# - Push on the torso: (30, 30, 0) N (42 N, 14 % of the 299 N weight) at the
#   base origin from t = 2.5 s to t = 3.0 s. On three feet the CoM is only about
#   8 cm from the support triangle's edges, so the push is smaller than Fig. 4's.
# - Default impedances: torso K = 1500 N/m (expected yield 30 / 1500 = 2 cm per
#   axis), swing foot K = 800 N/m (the estimate F-hat of the torso push is in the
#   QP; the swing foot should not see it).
name: fig07_hierarchical_push
description: "Fig. 7: swing foot held in the air while the torso is pushed"
scenario: stand
figure: fig07
duration: 5.0
stance:
  swing_leg: RF
  swing_lift: [0.05, 0.0, 0.10]
  swing_start: 1.0
  swing_time: 1.0
disturbances:
  - start: 2.5
    duration: 0.5
    force: [30.0, 30.0, 0.0]
    body: base
expect:
  - metric: torso_dev_max_push
    op: ">"
    value: 0.01
    description: "the torso yields to the push (more than 1 cm)"
  - metric: swing_dev_max_push
    op: "<"
    value: 0.005
    description: "the swing foot keeps tracking its target during the push (within 5 mm)"
  - metric: swing_scrape_ticks
    op: "=="
    value: 0
    description: "the raised foot never touches the ground"
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    description: "the stance feet's measured contact forces stay inside their cones"
  - metric: slip_max
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm"
  - metric: fall
    op: "=="
    value: 0
    description: "the robot keeps standing"
ci:
  duration: 1.5
