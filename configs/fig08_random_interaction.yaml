# Fig. 8 of Xin et al. (ICRA 2018): a person pokes the swing leg and the torso at
# random while the robot stands on three feet with the fourth raised. The paper
# shows the force on (a) the swing leg and (b) the torso over time (on the real
# robot); here the applied force is known, so the estimates are compared with it.
#
# Scenario (the paper gives no numbers; these are our choices):
# - The stance of Fig. 7: flat ground (friction 0.8, QP mu = 0.6), RF raised
#   10 cm and 5 cm forward during t = 1-2 s, the torso over the LF-LH-RH triangle.
# - random_pushes (pidexp/sim/pushes.py): 8 pushes in t = 2.5-9.5 s, one
#   per 0.875 s slot, alternating between the torso (base origin) and the RF
#   foot (the foot sphere's centre, offset (0.1, 0.02, -0.298) m in RF_SHANK);
#   each 0.3-0.6 s long, 15-30 N (a firm poke; 30 N on the foot deflects its
#   800 N/m impedance by ~4 cm, less than the 10 cm lift), horizontal direction
#   uniform, |f_z| up to 30 % of the force. Seed 8.
# - The claim "the estimate follows the applied force" is judged as a relative
#   rms error below 0.5 over the ticks the pushes act (the estimate of Eq. (21)
#   is built from the impedance errors and lags a step push by the impedance's
#   own response time).
name: fig08_random_interaction
description: "Fig. 8: random pushes on the raised swing leg and on the torso"
scenario: stand
figure: fig08
duration: 10.0
stance:
  swing_leg: RF
  swing_lift: [0.05, 0.0, 0.10]
  swing_start: 1.0
  swing_time: 1.0
random_pushes:
  seed: 8
  count: 8
  window: [2.5, 9.5]
  duration: [0.3, 0.6]
  force: [15.0, 30.0]
  vertical: 0.3
  targets:
    - {body: base}
    - {body: RF_SHANK, offset: [0.1, 0.02, -0.298]}
expect:
  - metric: fall
    op: "=="
    value: 0
    description: "the robot keeps its stance"
  - metric: slip_max
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm"
  - metric: cone_max_measured
    op: "<"
    value: 1.0
    description: "the stance feet's measured contact forces stay inside their cones"
  - metric: swing_scrape_ticks
    op: "=="
    value: 0
    description: "the raised foot is not pushed into the ground"
  - metric: fext_hat_rel_error_torso
    op: "<"
    value: 0.5
    description: "the torso estimate F-hat_x follows the pushes on the torso (relative rms error < 0.5)"
  - metric: fext_hat_rel_error_swing
    op: "<"
    value: 0.5
    description: "the swing-foot estimate follows the pushes on the swing foot (relative rms error < 0.5)"
ci:
  duration: 3.0
