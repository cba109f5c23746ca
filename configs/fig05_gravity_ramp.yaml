# Fig. 5 of Xin et al. (ICRA 2018): synthetic model error. The controller's model
# scales its gravity compensation from 100 % to 0 % while the robot stands; the
# estimated external force F-hat_x of Eq. (21) should absorb the missing term,
# F-hat_x -> h-hat - h (Eq. (28)), and the contact QP (which uses F-hat_x)
# should keep the contact forces inside the cones.
#
# Scenario (the paper gives no numbers; these are our choices):
# - The 15 deg slope of Fig. 10 (friction 0.5, QP mu = 0.45), so the cones
#   matter: standing already uses about half of each cone.
# - "Very high impedance gains": 10x the default torso stiffness, so that the
#   missing weight (299 N) sags the torso by only about 1.5 cm
#   (K_z = 20000 N/m). Damping 0.6 of critical for a 35 kg body
#   (D = 1.2 sqrt(K m)): 870 Ns/m along x/y, 1000 along z; the angular
#   damping keeps the default damping ratio scaled with sqrt(10).
# - Gravity compensation 100 % for 1 s, a linear ramp to 0 % from t = 1 s to
#   t = 6 s, then 2 s at 0 %.
name: fig05_gravity_ramp
description: "Fig. 5: gravity compensation ramped 100 % -> 0 % on the slope, high gains"
scenario: stand
figure: fig05
duration: 8.0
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
  gravity_comp:
    start: 1.0
    end: 0.0
    t_start: 1.0
    t_end: 6.0
expect:
  - metric: fext_hat_norm_final
    op: ">"
    value: 240.0
    after: 6.0  # [s] the ramp reaches 0 % at 6 s: a shorter run does not judge this claim
    description: "at 0 % compensation the estimate has absorbed most of the missing weight (> 80 % of m g = 299 N)"
  - metric: fext_hat_norm_initial
    op: "<"
    value: 30.0
    description: "at 100 % compensation the estimate is small (< 10 % of m g)"
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    after: 6.0
    description: "every stance foot's measured contact force stays inside its cone, at 0 % too"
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
