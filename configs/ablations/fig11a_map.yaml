# Claim map of Fig. 11(a): where does "robust to disturbances on the slope" hold? The
# paper pushes the robot on the 15 deg slope without stating the push's size or the
# floor's friction; our figure config chose 50 N (not reproduced: the downhill push
# slides the feet) and 15 N (reproduced) at friction 0.5.
#
# The figure's slope and controller, with the QP's mu tied to the floor
# (mu = 0.9 x sim.friction, the figure's 0.45 of 0.5). Each run has ONE push on the torso
# (1 s long, from t = 1 s, then 1 s of rest; 3 s), not the figure's four, so that each
# slice answers for one direction: up the slope (+x), down it (-x), across it (+y; the
# robot is left-right symmetric). The claims are the figure's three for each push:
# every foot inside its cone, slip < 3 mm, no fall.
# Three slices: push 10-80 N (step 10) x floor friction 0.30-0.60 (step 0.05), 56 runs
# each (168), then a refinement pass at the magnitude midpoints of the boundary (to 5 N).
#
# Outcomes recomputed from sweep.csv (`pidexp sweep --recompute`, no run) when the verdict
# began to take a value within round-off (1e-9) of its threshold as at it: one point moved,
# across the slope at friction 0.5, 65 N (peak cone 0.9999999999999999, the edge: "< 1.0"
# had held by the last bit), so across at 0.5 holds to 60 N (was 65 N).
# Regenerated on step-count time (85983d1, the code of 8d0d3cb; 180 runs, 5.0 min at load
# 4-6): every region as before; uphill 50 N at friction 0.35 (failing anyway: its feet
# slide 1.06 m) no longer falls by the end (it did at 2.86 s), peak cone within 5e-5.
#
# Run (one command; resumes, and rewrites results/fig11_slope_interaction/verdict.json's
# regions):
#   pidexp sweep configs/ablations/fig11a_map.yaml --workers 2
extends: ../fig11_slope_interaction.yaml
description: "Fig. 11(a)'s claims over push magnitude x floor friction on the 15° slope, one push per run"
duration: 3.0
controller: {mu: null, mu_fraction: 0.9}
disturbances:
  - {start: 1.0, duration: 1.0, force: [0.0, 0.0, 0.0], body: base}
variants: null
render: null
expect:
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    description: "every stance foot's measured contact force stays inside its cone"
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
sweep:
  holds: claims  # a run holds where every claim of the figure holds at its point
  figure: fig11_slope_interaction
  refine: true
  axes:
    disturbances.0.force@magnitude: {label: push, unit: N}
    sim.friction: {label: floor friction}
  slices:
    uphill:
      title: "push up the slope (+x)"
      grid:
        disturbances.0.force: {magnitude: {start: 10.0, stop: 80.0, step: 10.0}, direction_deg: [0.0]}
        sim.friction: {start: 0.30, stop: 0.60, step: 0.05}
      x: disturbances.0.force@magnitude
      y: sim.friction
    downhill:
      title: "push down the slope (-x)"
      grid:
        disturbances.0.force: {magnitude: {start: 10.0, stop: 80.0, step: 10.0}, direction_deg: [180.0]}
        sim.friction: {start: 0.30, stop: 0.60, step: 0.05}
      x: disturbances.0.force@magnitude
      y: sim.friction
    across:
      title: "push across the slope (+y)"
      grid:
        disturbances.0.force: {magnitude: {start: 10.0, stop: 80.0, step: 10.0}, direction_deg: [90.0]}
        sim.friction: {start: 0.30, stop: 0.60, step: 0.05}
      x: disturbances.0.force@magnitude
      y: sim.friction
