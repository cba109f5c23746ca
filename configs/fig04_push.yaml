# Fig. 4 of Xin et al. (ICRA 2018): optimising the contact forces with and
# without the estimated external force F-hat_x in the QP of Eq. (25).
#
# Scenario (the paper gives no numbers; these are our choices):
# - ANYmal stands on flat ground whose friction is mu = 0.5 (a smooth floor);
#   the QP assumes mu = 0.45, 10 % below the true value, as the paper does.
# - A constant push of (45, 45, 0) N (64 N, 21 % of the robot's 299 N weight)
#   acts on the torso's base origin from t = 1 s to t = 4 s. Diagonal, so that
#   both the narrow coronal and the long sagittal support matter, and small
#   enough that no foot unloads (a 80 N sideways push lifts the right feet).
# - Torso impedance K = 1500 N/m, D = 150 Ns/m (linear): the torso yields ~4 cm.
name: fig04_push
description: "Fig. 4: push on the torso, contact QP with and without the estimated external force"
scenario: stand
figure: fig04
duration: 6.0
sim:
  friction: 0.5
controller:
  mu: 0.45
disturbances:
  - start: 1.0
    duration: 3.0
    force: [45.0, 45.0, 0.0]
    body: base
# The contact-force prediction eta of Eq. (24) is the consistent one (it includes
# tau_u and the push's own acceleration). Eq. (24) as printed can be tried with
# --set controller.contact_prediction=printed: there the feet slide and the run
# diverges (see README, "Fig. 4").
variants:
  without_fx:
    controller: {use_fext_hat: false}
  with_fx:
    controller: {use_fext_hat: true}
expect:
  - metric: cone_max_measured
    variant: with_fx
    op: "<"
    value: 0.95
    after: 4.0  # [s] the claim's event is the whole push, to its release at 4 s
    description: "with F-hat_x every stance foot stays inside its cone, with margin (MuJoCo's measured forces)"
    known_failure: >-
      during the push RH is held at 0.90 of its cone (the QP's mu = 0.45 of 0.5), but when the
      step push ends at t = 4 s the estimate still holds the push for a few ticks and RH reaches 0.98
  - metric: cone_max_measured
    variant: without_fx
    op: ">="
    value: 0.99
    after: 4.0
    description: "without F-hat_x a foot's force reaches the edge of its cone"
    known_failure: >-
      with the consistent prediction the torso impedance force that balances the push is already
      in tau_u, so leaving F-hat_x out changes eta little; here it errs on the safe side (max 0.86)
  - metric: cone_max_measured
    variant: without_fx
    op: ">"
    other: with_fx
    after: 4.0
    description: "leaving F-hat_x out of the QP uses more of the friction cone"
    known_failure: "same cause: without F-hat_x the max is 0.86, with it 0.98 (at the push's release)"
  - metric: slip_max
    variant: with_fx
    op: "<"
    value: 0.003
    description: "with F-hat_x no stance foot slides more than 3 mm"
  - metric: fall
    variant: with_fx
    op: "=="
    value: 0
    description: "the robot keeps standing"
ci:
  duration: 2.0
# `pidexp run --render`: a snapshot near the end of the push, seen across its direction.
render:
  times: [3.5]
