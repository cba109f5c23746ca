# Claim map of Fig. 11(b): where does "the robot walks up the 15 deg slope" hold? The
# paper states the slope, not the floor's friction nor how far the torso moves over each
# support triangle; our figure config chose friction 0.5 and a support margin of 5 cm.
#
# Today's gait moves the torso (its centre of mass, seen along gravity) into each coming
# support triangle shrunk by `walk.support_margin` (docs/WALKING.md, "Where the torso
# goes"): that margin is the torso-shift axis here. 0 puts the centre of mass on the
# triangle's edge (the least shift), 10 cm leaves little room in the triangle (the point
# of most room where none is left).
#
# The figure's walk, all eight claims as stated there (the known failure at every tick
# included: a point holds only where every claim's comparison is true), with the QP's mu
# tied to the floor (mu = 0.9 x sim.friction, the figure's 0.45 of 0.5), at FULL length
# (32 s; 1.5 m up the slope is one of the claims, so a shorter horizon could not judge it).
# One slice: support margin 0-10 cm (step 5; the figure's 5 cm among them) x floor
# friction 0.40-0.70 (step 0.10; the figure's 0.5 among them): 12 walks, then a
# refinement pass at the margin midpoints where neighbours differ in whether every claim
# holds (2.5 cm steps there). That coarse grid is what the budget allows (~10 min on two
# workers; a 32-s walk takes 1.5-3.5 min on this shared machine, a fall ends its run);
# a finer one is a matter of steps. Ran on the final gait of this session (18 walks in
# 241 s on two workers, load ~3; the runs' commits are 025691d and 7d608e7, the latter
# since reworded as 77818eefd4 with the same code: a logging fix that changes no metric):
# every claim holds at a support margin of 5 cm for friction 0.7 only (peak cone 0.992).
# At 0.5 and 0.6 (the figure's own point among them) a stance foot reaches its cone's edge
# for a tick (0.9999999999999999 and 0.9999999999999997): the every-tick cone claim (the
# figure's known failure) fails there since the verdict takes a value within round-off
# of its threshold as at it (outcomes recomputed from sweep.csv with `pidexp sweep
# --recompute`, no walk rerun; before, "<" passed by the last bit and these two cells
# held); at
# 2.5 cm the settled and every-tick cone claims fail (1.0 reached); margin 0 and 7.5-10
# cm fall, and every margin at friction 0.4 (the QP's pyramid at 0.9 x 0.4 allows 0.255
# per axis, less than tan 15 deg = 0.268). The first map (on main 5faa3a3's gait, before
# the shorter start ramp) held only at 5 cm on friction 0.7.
# Regenerated on step-count time (85983d1, the code of 8d0d3cb): 14 walks in 60 s (load
# 4-6), the same region (5 cm at 0.7 only, peak cone 0.992); 5 cm at 0.5 and 0.6 now reach
# 1.0; the refinement runs only at 0.7 (where a point holds), so the 4 midpoints at 0.5
# and 0.6 of the 18-walk map (refined before the round-off rule) are not run.
# Regenerated again (b3b68f9) when the settled cone peak learned to leave out an impact
# the walk's end cuts off before its detection: at 5 cm / 0.7 LF lands 4 ticks before the
# end and RH's spike at the last tick (0.984) was the peak; now 0.907. 14 walks in 81 s
# (load ~4); every other value and the region as before.
#
# Run (one command; resumes, and rewrites results/fig11_slope_walk/verdict.json's regions):
#   pidexp sweep configs/ablations/fig11b_map.yaml --workers 2
extends: ../fig11_slope_walk.yaml
description: "Fig. 11(b)'s claims over support margin (torso shift) x floor friction on the 15° slope"
controller: {mu: null, mu_fraction: 0.9}
render: null
sweep:
  holds: claims  # a run holds where every claim of the figure holds at its point
  figure: fig11_slope_walk
  refine: true
  axes:
    walk.support_margin: {label: support margin, unit: m}
    sim.friction: {label: floor friction}
  slices:
    margin_friction:
      title: "support margin of the torso's shift into each support triangle x floor friction"
      grid:
        walk.support_margin: {start: 0.0, stop: 0.10, step: 0.05}
        sim.friction: {start: 0.40, stop: 0.70, step: 0.10}
      x: walk.support_margin
      y: sim.friction
