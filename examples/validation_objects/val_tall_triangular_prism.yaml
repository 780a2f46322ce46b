# Validation only (tuning the reconstruction and the physics predictor; never a test object).
type: prism
polygon: [[0.14434, 0.0], [-0.07217, 0.125], [-0.07217, -0.125]]
height: 0.40
mass: 0.8
