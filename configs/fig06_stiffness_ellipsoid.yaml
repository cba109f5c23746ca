# Fig. 6 of Xin et al. (ICRA 2018): shaping the torso's stiffness ellipsoid.
# The support polygon of a standing quadruped is narrow in the coronal plane
# (y, about 0.2 m half-width) and long in the sagittal one (x, about 0.35 m
# half-length), so the torso should be stiffer along y.
#
# Scenario (the paper gives no numbers; these are our choices):
# - Flat ground, friction 0.8 (default), QP mu = 0.6 (default).
# - The same push in both variants: (-40, -40, 0) N (57 N, 19 % of the robot's
#   299 N weight) at the front-left top corner of the torso box
#   (offset (0.2655, 0.135, 0.08) m in the base frame, pointing back and to the
#   right, into the body), from t = 1 s to t = 2.5 s, long enough for the torso
#   to settle at its deflection F / K.
# - isotropic: the default linear stiffness, K_x = K_y = 1500 N/m
#   (expected deflection 40 / 1500 = 2.7 cm on both axes).
# - coronal_stiff: K_y raised 3x to 4500 N/m, so that the ellipsoid is about as
#   elongated as the support polygon (0.35 / 0.2 m ~ 1.75 in length, 1.75^2 ~ 3
#   in stiffness); D_y scaled by sqrt(3) to keep the damping ratio
#   (expected y deflection 40 / 4500 = 0.9 cm).
name: fig06_stiffness_ellipsoid
description: "Fig. 6: isotropic vs coronally stiffer torso, push at a torso corner"
scenario: stand
figure: fig06
duration: 4.0
disturbances:
  - start: 1.0
    duration: 1.5
    force: [-40.0, -40.0, 0.0]
    body: base
    offset: [0.2655, 0.135, 0.08]
variants:
  isotropic:
    controller:
      torso:
        stiffness: [1500, 1500, 2000, 400, 400, 300]
        damping: [150, 150, 180, 40, 40, 30]
  coronal_stiff:
    controller:
      torso:
        stiffness: [1500, 4500, 2000, 400, 400, 300]
        damping: [150, 260, 180, 40, 40, 30]
expect:
  - metric: torso_dev_max_axis.y
    variant: coronal_stiff
    op: "<"
    other: isotropic
    description: "the coronal (y) deflection shrinks with the shaped ellipsoid"
  - metric: torso_dev_ratio_yx
    variant: isotropic
    op: ">"
    value: 0.67
    description: "isotropic: sagittal and coronal deflections have about the same size (y/x > 2/3)"
  - metric: torso_dev_ratio_yx
    variant: coronal_stiff
    op: "<"
    value: 0.5
    description: "coronal_stiff: the coronal deflection is less than half the sagittal one (K ratio 3)"
  - metric: torso_dev_max_axis.x
    variant: coronal_stiff
    op: ">"
    value: 0.02
    description: "coronal_stiff: the sagittal deflection is not reduced (still > 2 cm, as F / K_x = 2.7 cm)"
  - metric: cone_max_measured
    variant: coronal_stiff
    op: "<"
    value: 1.0
    description: "measured contact forces stay inside the cones"
  - metric: cone_max_measured
    variant: isotropic
    op: "<"
    value: 1.0
    description: "measured contact forces stay inside the cones"
  - metric: slip_max
    variant: coronal_stiff
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm"
  - metric: slip_max
    variant: isotropic
    op: "<"
    value: 0.003
    description: "no stance foot slides more than 3 mm"
  - metric: fall
    variant: isotropic
    op: "=="
    value: 0
    description: "the robot keeps standing"
  - metric: fall
    variant: coronal_stiff
    op: "=="
    value: 0
    description: "the robot keeps standing"
ci:
  duration: 1.5
