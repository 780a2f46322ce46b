# Validation only (never a test object): a cylinder, r 0.12 m, h 0.16 m, 0.7 kg.
type: cylinder
radius: 0.12
height: 0.16
mass: 0.7
