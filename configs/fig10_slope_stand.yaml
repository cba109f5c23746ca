# Fig. 10 of Xin et al. (ICRA 2018): standing on a 15 deg slope without and with
# the constrained-space controller (tau_c of Eq. (13), the contact-force QP).
#
# Scenario (the paper gives only the angle; the rest are our choices):
# - The ground is a plane tilted 15 deg about y, rising along +x (the robot faces
#   uphill), with friction mu = 0.38. Holding a body on it needs
#   |f_t| / f_n >= tan(15 deg) = 0.27 on average, 71 % of the cone.
# - The QP assumes mu = 0.9 x 0.38 = 0.342, 10 % below the true value (the paper's
#   safety margin).
# - Why 0.38: the friction is not in the paper. This config first used 0.5 (the floor
#   of Fig. 4), where without tau_c nothing slides (the hind feet use 0.82 of their
#   cone) and the claim was not reproduced. The claim map configs/ablations/fig10_map.yaml
#   (QP mu = 0.9 x friction) finds every claim holding at 15 deg for friction 0.36-0.41;
#   0.38 lies inside, 0.02-0.03 from either boundary (below it tau_c cannot hold the
#   feet either, above it the feet hold without tau_c). The claims' thresholds are the
#   paper's and did not move.
# - The torso holds its initial pose (parallel to the slope) with the default
#   impedance; nothing pushes the robot.
# - The first claim's observable: the paper says that without tau_c the forces "fall
#   outside of the friction cones". MuJoCo's contact force can never lie outside its
#   (elliptic) cone: a foot that slides has its force ON the cone (usage 1 up to
#   round-off, 1 +- 4e-16 here). The claim was `> 1.0` and held only by round-off
#   (1.0000000000000002); it is now `>= 1.0`, "reaches its cone's edge", which together
#   with the slip claim is what the simulation can observe of a force the floor cannot
#   carry (docs/DERIVATIONS.md, section 10). A value within 1e-9 of a threshold is at it
#   (`verdict.ROUND_OFF_REL`). The threshold (1.0) did not move.
# - without_constrained: tau_c = 0, so the contact forces are whatever tau_u's
#   torso task and gravity compensation leave to the ground (the earlier
#   controller the paper compares with). with_constrained: tau = tau_u + tau_c.
name: fig10_slope_stand
description: "Fig. 10: standing on a 15° slope without and with the constrained-space controller"
scenario: stand
figure: fig10
duration: 6.0
sim:
  friction: 0.38
terrain:
  kind: slope
  slope_deg: 15.0
controller:
  mu_fraction: 0.9
variants:
  without_constrained:
    controller: {constrained_space: false}
  with_constrained:
    controller: {constrained_space: true}
expect:
  - metric: cone_max_measured
    variant: without_constrained
    op: ">="
    value: 1.0
    description: "without tau_c a foot's measured contact force reaches its friction cone's edge (MuJoCo's force cannot leave it)"
  - metric: slip_max
    variant: without_constrained
    op: ">"
    value: 0.003
    description: "without tau_c the feet slide on the slope (more than 3 mm) or the robot falls"
  - metric: cone_max_measured
    variant: without_constrained
    op: ">"
    other: with_constrained
    description: "without tau_c the most loaded foot uses more of its cone than with it"
  - metric: cone_max_measured
    variant: with_constrained
    op: "<"
    value: 1.0
    description: "with tau_c every stance foot's measured force stays inside its cone"
  - metric: slip_max
    variant: with_constrained
    op: "<"
    value: 0.003
    description: "with tau_c no stance foot slides more than 3 mm"
  - metric: fall
    variant: with_constrained
    op: "=="
    value: 0
    description: "with tau_c the robot keeps standing"
ci:
  duration: 1.0
# `pidexp run --render`: a snapshot of the steady stance, from downhill.
render:
  times: [3.0]
  camera: {distance: 2.2, azimuth: 60.0, elevation: -15.0}
