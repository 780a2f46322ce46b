# Validation only (the reconstruction's round test; never a test object): a regular hexagon, 5 cm circumradius.
type: prism
polygon: [[0.05, 0.0], [0.025, 0.0433], [-0.025, 0.0433], [-0.05, 0.0], [-0.025, -0.0433], [0.025, -0.0433]]
height: 0.15
mass: 0.4
