# Claim map of Fig. 10: where does the paper's claim hold? "Without tau_c the contact
# forces leave the friction cones, the feet slide and the robot falls; with tau_c the
# forces stay inside and the robot stands." The paper states the slope (15 deg) but not
# the friction; our figure config chose 0.5, where without tau_c nothing slides.
#
# The figure's own config (both variants, all six claims, 6 s), with the QP's mu tied
# to the floor: mu = 0.9 x sim.friction (the figure's 0.45 of 0.5), so that no grid
# point gives the QP more friction than the floor has.
# Two slices: floor friction 0.30-0.60 (step 0.02) x slope 10-20 deg (step 2), both
# variants at every point (192 runs), and the same frictions at the figure's 15 deg
# (32 runs); then a refinement pass at the friction midpoints where neighbouring points
# differ (the boundary to 0.01).
#
# The first claim is "without tau_c a foot's force reaches its cone's edge" (>= 1.0; it was
# "> 1.0", which MuJoCo's cone-bounded force meets only by round-off: docs/DERIVATIONS.md
# section 10). Recomputed from sweep.csv on that claim and the round-off rule (a value
# within 1e-9 of its threshold is at it; `pidexp sweep --recompute`, no run): at 15 deg
# friction 0.36-0.41 as before; at 14 deg 0.34-0.40 (was 0.33-0.40: at 0.33 tau_c's feet
# reached 0.9999999999999999, their cone's edge, and "< 1.0" had held by the last bit).
# Regenerated on step-count time (8d0d3cb, 244 runs, 6.6 min at load 4-6): every point's
# outcome and failing claims as before (peak cone within 8e-6 relative).
#
# Run (one command; resumes, and rewrites results/fig10_slope_stand/verdict.json's regions):
#   pidexp sweep configs/ablations/fig10_map.yaml --workers 2
extends: ../fig10_slope_stand.yaml
description: "Fig. 10's claims over floor friction x slope (QP mu = 0.9 x floor friction)"
controller: {mu: null, mu_fraction: 0.9}
sweep:
  holds: claims  # a run holds where every claim of the figure holds at its point
  figure: fig10_slope_stand
  refine: true
  axes:
    sim.friction: {label: floor friction}
    terrain.slope_deg: {label: slope, unit: "°"}
  slices:
    friction_slope:
      title: "floor friction x slope (QP mu = 0.9 x floor friction)"
      grid:
        sim.friction: {start: 0.30, stop: 0.60, step: 0.02}
        terrain.slope_deg: {start: 10.0, stop: 20.0, step: 2.0}
      x: sim.friction
      y: terrain.slope_deg
    friction_at_15:
      title: "floor friction at the figure's 15° slope"
      grid:
        sim.friction: {start: 0.30, stop: 0.60, step: 0.02}
        terrain.slope_deg: [15.0]
      x: sim.friction
