# Validation only (the reconstruction's round test; never a test object): a regular octagon, 10 cm circumradius.
type: prism
polygon: [[0.0924, 0.0383], [0.0383, 0.0924], [-0.0383, 0.0924], [-0.0924, 0.0383], [-0.0924, -0.0383], [-0.0383, -0.0924], [0.0383, -0.0924], [0.0924, -0.0383]]
height: 0.15
mass: 0.5
