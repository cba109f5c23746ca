# Fig. 11(a) of Xin et al. (ICRA 2018): interaction on the 15 deg slope (part
# (b), walking up the slope, belongs to the locomotion issue).
#
# Scenario (the paper gives no numbers; these are our choices):
# - The slope of Fig. 10: 15 deg, friction 0.5, QP mu = 0.45; the full
#   controller (constrained space and F-hat_x in the QP).
# - Four pushes on the torso's base origin, each for 1 s with 1 s of rest
#   between them: up the slope (+x) at t = 1 s, down the slope (-x) at t = 3 s,
#   to the left (+y) at t = 5 s, to the right (-y) at t = 7 s.
# - push_50N: 50 N (17 % of the 299 N weight), the size first chosen. It is
#   inside the true friction (downhill the feet need 0.83 of mu = 0.5 on
#   average) but not inside the QP's cone: the inscribed pyramid with mu = 0.45
#   allows |f_t| <= 0.318 f_n per axis, the slope alone takes 0.268, so downhill
#   the QP can absorb at most (0.318 * 289 - 77) / (0.966 - 0.318 * 0.259) = 16 N.
#   The QP runs on its slack, the front feet reach their cone edge, unload and
#   the simulation diverges at t = 3.36 s (shown in the figure; a diverged run
#   has no metrics, so this variant carries no expectations).
# - push_15N: 15 N, the largest round push inside the QP's cone on every axis
#   by the computation above (not tuned from runs).
name: fig11_slope_interaction
description: "Fig. 11(a): pushes from four directions while standing on the 15° slope"
scenario: stand
figure: fig11
duration: 9.5
sim:
  friction: 0.5
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
disturbances:
  - {start: 1.0, duration: 1.0, force: [50.0, 0.0, 0.0], body: base}
  - {start: 3.0, duration: 1.0, force: [-50.0, 0.0, 0.0], body: base}
  - {start: 5.0, duration: 1.0, force: [0.0, 50.0, 0.0], body: base}
  - {start: 7.0, duration: 1.0, force: [0.0, -50.0, 0.0], body: base}
variants:
  push_50N: {}
  push_15N:
    disturbances:
      - {start: 1.0, duration: 1.0, force: [15.0, 0.0, 0.0], body: base}
      - {start: 3.0, duration: 1.0, force: [-15.0, 0.0, 0.0], body: base}
      - {start: 5.0, duration: 1.0, force: [0.0, 15.0, 0.0], body: base}
      - {start: 7.0, duration: 1.0, force: [0.0, -15.0, 0.0], body: base}
expect:
  - metric: cone_max_measured
    variant: push_15N
    op: "<"
    value: 1.0
    description: "every stance foot's measured contact force stays inside its cone"
  - metric: slip_max
    variant: push_15N
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm"
  - metric: fall
    variant: push_15N
    op: "=="
    value: 0
    description: "the robot keeps standing"
  - metric: fall
    variant: push_50N
    op: "=="
    value: 0
    description: "50 N pushes: the robot keeps standing"
    known_failure: >-
      the downhill 50 N push (t = 3 s) needs more tangential force than the QP's cones allow on
      the slope (mu 0.45 inscribed: 0.318 per axis, the slope alone takes 0.268); the front feet
      reach their cone edge, slide (0.9 m) and the robot tips over at t = 3.68 s
  - metric: slip_max
    variant: push_50N
    op: "<"
    value: 0.003
    description: "50 N pushes: no stance foot slides more than 3 mm"
    known_failure: "same cause: the feet slide 0.9 m before the fall"
ci:
  duration: 1.5
# `pidexp run --render`: a snapshot during the downhill push (the 50 N feet are sliding), from the side.
render:
  times: [3.3]
  camera: {distance: 2.0, azimuth: 80.0, elevation: -12.0}
