# Validation only (never a test object): a 0.26 x 0.16 x 0.18 m box, 0.6 kg.
type: box
size: [0.26, 0.16, 0.18]
mass: 0.6
