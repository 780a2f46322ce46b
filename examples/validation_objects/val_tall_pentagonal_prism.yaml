# Validation only (tuning the reconstruction and the physics predictor; never a test object).
type: prism
polygon: [[0.11, 0.0], [0.03399, 0.10462], [-0.08899, 0.06466], [-0.08899, -0.06466], [0.03399, -0.10462]]
height: 0.40
mass: 0.8
