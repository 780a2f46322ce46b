# Validation only (tuning the reconstruction and the physics predictor; never a test object).
type: box
size: [0.20, 0.16, 0.42]
mass: 0.7
