# Validation only (never a test object): a 0.22 m square prism with every vertical edge
# rounded (radius 0.05 m), 0.15 m tall, 0.5 kg.
type: prism
polygon: [[0.11, 0.11], [-0.11, 0.11], [-0.11, -0.11], [0.11, -0.11]]
height: 0.15
round_radius: 0.05
mass: 0.5
