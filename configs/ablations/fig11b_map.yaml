# Claim map of Fig. 11(b): where does "the robot walks up the 15 deg slope" hold? The
# paper states the slope, not the friction nor how far the torso shifts over each
# support triangle; our figure config chose friction 0.5 and shifts of 100 % (not
# reproduced: the downhill hind leg runs out of reach) and 60 % (reproduced).
#
# The figure's walk (today's gait; the locomotion work re-runs this map when the gait
# changes) with the QP's mu tied to the floor (mu = 0.9 x sim.friction, the figure's
# 0.45 of 0.5). The torso shift is an axis here instead of the figure's two variants, so
# each run is one walk (14 s) judged by the claims of the figure's shift_60 variant:
# no fall, more than 0.15 m climbed, slip < 3 mm, every foot inside its cone, no joint
# torque at the 80 Nm limit.
# One slice: torso shift 0.3-1.0 (step 0.1; the figure's 0.6 and 1.0 among them) x
# floor friction 0.36-0.60 (step 0.12): 24 walks, no refinement pass. That coarse grid
# is what the budget allows on the shared machine (a 14-s walk takes up to ~150 s
# there); a finer one is a matter of steps and `refine: true`.
#
# Run (one command; resumes, and rewrites results/fig11_slope_walk/verdict.json's regions):
#   pidexp sweep configs/ablations/fig11b_map.yaml --workers 2
extends: ../fig11_slope_walk.yaml
description: "Fig. 11(b)'s claims over torso shift x floor friction on the 15° slope"
controller: {mu: null, mu_fraction: 0.9}
variants: null
expect:
  - metric: falls
    op: "=="
    value: 0
    description: "the robot walks up the slope without falling"
  - metric: walk_distance
    op: ">"
    value: 0.15
    description: "it climbs more than 0.15 m (commanded: 0.02 m/s for 12.5 s = 0.25 m)"
  - metric: slip_max
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm (as in Fig. 11(a))"
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    description: "the stance feet's measured contact forces stay inside their cones"
  - metric: tau_max
    op: "<"
    value: 80.0
    description: "no joint torque reaches ANYmal's 80 Nm actuator limit"
sweep:
  figure: fig11_slope_walk
  refine: false
  axes:
    walk.torso_shift: {label: torso shift}
    sim.friction: {label: floor friction}
  slices:
    shift_friction:
      title: "torso shift towards each support triangle's centroid x floor friction"
      grid:
        walk.torso_shift: {start: 0.3, stop: 1.0, step: 0.1}
        sim.friction: {start: 0.36, stop: 0.60, step: 0.12}
      x: walk.torso_shift
      y: sim.friction
