# Fig. 11(b) of Xin et al. (ICRA 2018): walking up the 15 deg slope.
#
# Scenario (the paper gives no numbers; these are our choices, fixed before the run):
# - The slope of Figs. 10 and 11(a): 15 deg, friction 0.5, QP mu = 0.45, the full
#   controller. The walk goes uphill (+x). Footholds lie on the plane of the stance
#   feet (exact on the slope).
# - The friction budget sets the pace. The inscribed pyramid allows |f_t| <= 0.318 f_n
#   per axis, the slope alone takes tan 15 deg = 0.268, so the torso may accelerate
#   along the slope by at most g (0.318 cos 15 - sin 15) = 0.48 m/s^2. A minimum-jerk
#   shift of d in T peaks at 5.77 d / T^2: shifts along x of about 0.1 m need
#   T >= 1.1 s, so shift_time 1.2 s. Swing 0.8 s (a 3 kg leg at its 1.4 m/s^2 peak
#   pushes 4 N on the stance feet, under the 0.05 * 289 = 14 N margin). Load 0.2 s.
# - 0.02 m/s uphill: a cycle of 4 * 2.2 = 8.8 s, steps of 0.18 m (shorter than the
#   0.28 m of Fig. 9: uphill the hind feet are lower and further from the hips).
# - The torso stands vertically above the weighted mean of the feet (its CoM over
#   the support, not 0.13 m downhill of it as along the normal); it moves there in
#   the first 1.5 s (peak 0.33 m/s^2).
# - Variants: how far the torso shifts towards each support triangle's centroid.
#   shift_100 goes all the way (as in Fig. 9); shift_60 goes 60 % of the way (its
#   CoM stays about 6.5 cm inside the triangle's edges instead of 11 cm).
name: fig11_slope_walk
description: "Fig. 11(b): static walk up the 15° slope"
scenario: walk
figure: fig11b
duration: 14.0
sim:
  friction: 0.5
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu: 0.45
walk:
  velocity: [0.02, 0.0]
  start: 1.5
  shift_time: 1.2
  swing_time: 0.8
  load_time: 0.2
variants:
  shift_100: {walk: {torso_shift: 1.0}}
  shift_60: {walk: {torso_shift: 0.6}}
expect:
  - metric: falls
    variant: shift_60
    op: "=="
    value: 0
    description: "the robot walks up the slope without falling"
  - metric: walk_distance
    variant: shift_60
    op: ">"
    value: 0.15
    description: "it climbs more than 0.15 m (commanded: 0.02 m/s for 12.5 s = 0.25 m)"
  - metric: slip_max
    variant: shift_60
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm (as in Fig. 11(a))"
  - metric: cone_max_measured
    variant: shift_60
    op: "<"
    value: 1.0
    description: "the stance feet's measured contact forces stay inside their cones"
  - metric: tau_max
    variant: shift_60
    op: "<"
    value: 80.0
    description: "no joint torque reaches ANYmal's 80 Nm actuator limit"
  - metric: falls
    variant: shift_100
    op: "=="
    value: 0
    description: "torso over the triangle's centroid: the robot walks up without falling"
    known_failure: >-
      the third shift (before RH lifts) moves the torso over the LF-RF-LH triangle, to
      x = 0.15 m while the RH foot stands at x = -0.35 m and 0.13 m lower on the slope:
      the RH leg stretches to its full length (hip to foot 0.60 m, knee 1.0 -> 0.19 rad
      at t = 6.73 s, straight at 6.78 s), passes through its singularity, the feet slide
      (0.75 m) and the robot falls at t = 6.99 s (after the singularity the run is chaotic:
      builds that agree to 1e-12 per tick fall 0.3 s apart). With the torso 60 % of the way
      (shift_60) the leg keeps its reach
ci:
  duration: 3.0
