"""What moves the camera: the Panda (pinocchio), the ideal Cartesian device, joint dynamics
and the believed kinematics."""
