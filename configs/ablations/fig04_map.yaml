# Claim map of Fig. 4: is there any push where F-hat_x in the contact QP lowers the peak
# measured cone usage, as the paper claims? The paper states neither the push's size,
# direction or time profile nor the floor's friction; our figure config chose a 64 N
# diagonal step push of 3 s on a floor of friction 0.5 (not reproduced).
#
# The figure's own config (variants without_fx / with_fx, all five claims) with the
# QP's mu tied to the floor (mu = 0.9 x sim.friction: 0.45 of 0.5 as in the figure),
# run for 5 s instead of 6 s (the step push ends at 4 s, where the figure's peak cone
# usage is; 1 s after it is left to see a fall). Four slices, two for each contact-force
# prediction (eta of Eq. (24): the consistent one, the default, and the printed one):
# - magnitude 20-120 N (step 20) x direction 0-180 deg (step 45) of a step push (1 s to
#   4 s, as in the figure). Only the left half-plane: ANYmal and its stance are
#   mirror-symmetric about the sagittal plane, so a push at -a mirrors the one at a;
# - magnitude 20-120 N (step 20) x time profile at the figure's direction (45 deg): the
#   figure's step (3 s), a ramp (up over 1 s, held 1 s, down over 1 s) and short impulses
#   of 0.2 and 0.05 s, each from t = 1 s.
# In the first map (step 50 N) both variants gave the same run at 20 N and every step
# push fell at 120 N, so the claims change inside 20-120 N.
# A first pass of 108 points (216 runs), then a refinement pass: nothing holds anywhere,
# so it runs the magnitude midpoint between neighbours whose failing claims differ
# (where each claim flips, to 10 N): 272 runs, first 32 min on two workers at a load of
# 8-13 on main 5faa3a3's code; regenerated on step-count time (pushes from their declared
# tick) at 8d0d3cb in 8.5 min (load 4-6): every region as before.
# Found: every claim holds nowhere with the consistent prediction; with the printed
# Eq. (24) at 80 N along +-x (step) and for a 60 N ramp at 45 deg (docs/DERIVATIONS.md,
# section 9). The figure's own point (64 N at 45 deg, consistent) stays where it was.
# Direction 0 deg pushes along +x (forward), 90 deg to the left (+y).
#
# Run (one command; resumes, and rewrites results/fig04_push/verdict.json's regions):
#   pidexp sweep configs/ablations/fig04_map.yaml --workers 2
extends: ../fig04_push.yaml
description: "Fig. 4's claims over push magnitude x direction and x time profile, consistent and printed prediction"
controller: {mu: null, mu_fraction: 0.9}
render: null
duration: 5.0
sweep:
  holds: claims  # a run holds where every claim of the figure holds at its point
  figure: fig04_push
  refine: true
  axes:
    disturbances.0.force@magnitude: {label: push, unit: N}
    disturbances.0.force@direction: {label: direction, unit: "°"}
    profile: {label: time profile}
  slices:
    direction_consistent:
      title: "consistent prediction: step push 1-4 s, magnitude x direction"
      set: {controller.contact_prediction: consistent}
      grid:
        disturbances.0.force:
          magnitude: {start: 20.0, stop: 120.0, step: 20.0}
          direction_deg: {start: 0.0, stop: 180.0, step: 45.0}
      x: disturbances.0.force@magnitude
      y: disturbances.0.force@direction
    direction_printed:
      title: "printed Eq. (24): step push 1-4 s, magnitude x direction"
      set: {controller.contact_prediction: printed}
      grid:
        disturbances.0.force:
          magnitude: {start: 20.0, stop: 120.0, step: 20.0}
          direction_deg: {start: 0.0, stop: 180.0, step: 45.0}
      x: disturbances.0.force@magnitude
      y: disturbances.0.force@direction
    profile_consistent:
      title: "consistent prediction: push at 45°, magnitude x time profile"
      set: {controller.contact_prediction: consistent}
      grid:
        disturbances.0.force: {magnitude: {start: 20.0, stop: 120.0, step: 20.0}, direction_deg: [45.0]}
        profile:
          cases:
            "step 3 s": {disturbances.0.duration: 3.0}
            "ramp 1+1+1 s": {disturbances.0.duration: 3.0, disturbances.0.rise: 1.0, disturbances.0.fall: 1.0}
            "impulse 0.2 s": {disturbances.0.duration: 0.2}
            "impulse 0.05 s": {disturbances.0.duration: 0.05}
      x: disturbances.0.force@magnitude
      y: profile
    profile_printed:
      title: "printed Eq. (24): push at 45°, magnitude x time profile"
      set: {controller.contact_prediction: printed}
      grid:
        disturbances.0.force: {magnitude: {start: 20.0, stop: 120.0, step: 20.0}, direction_deg: [45.0]}
        profile:
          cases:
            "step 3 s": {disturbances.0.duration: 3.0}
            "ramp 1+1+1 s": {disturbances.0.duration: 3.0, disturbances.0.rise: 1.0, disturbances.0.fall: 1.0}
            "impulse 0.2 s": {disturbances.0.duration: 0.2}
            "impulse 0.05 s": {disturbances.0.duration: 0.05}
      x: disturbances.0.force@magnitude
      y: profile
