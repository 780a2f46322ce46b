# The large box of the paper's real-robot experiment, 0.35 x 0.16 x 0.15 m.
type: box
size: [0.35, 0.16, 0.15]
mass: 0.5
