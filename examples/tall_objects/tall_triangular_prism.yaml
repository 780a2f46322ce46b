# Tall objects (test set): an equilateral triangular prism, side 0.28 m, 0.35 m tall.
type: prism
polygon: [[0.16166, 0.0], [-0.08083, 0.14], [-0.08083, -0.14]]
height: 0.35
mass: 0.8
