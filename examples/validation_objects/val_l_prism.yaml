# Validation only (tuning the reconstruction and the physics predictor; never a test object).
type: prism
polygon: [[-0.1, -0.1], [0.12, -0.1], [0.12, -0.02], [-0.02, -0.02], [-0.02, 0.12], [-0.1, 0.12]]
height: 0.22
mass: 0.6
