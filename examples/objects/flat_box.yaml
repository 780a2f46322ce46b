# Not in the library: a wide, low box (0.30 x 0.25 x 0.12 m), heavier than the training cube.
type: box
size: [0.30, 0.25, 0.12]
mass: 0.8
