# Validation only (tuning the reconstruction and the physics predictor; never a test object).
type: cylinder
radius: 0.09
height: 0.45
mass: 0.7
