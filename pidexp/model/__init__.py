"""The robot: one URDF -> pinocchio model + MuJoCo model (robot), state conventions (state)."""
