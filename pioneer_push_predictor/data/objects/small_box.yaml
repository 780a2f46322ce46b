# The small box of the paper's real-robot experiment, 0.22 x 0.17 x 0.12 m.
type: box
size: [0.22, 0.17, 0.12]
mass: 0.5
