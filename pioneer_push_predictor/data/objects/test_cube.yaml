# The paper's test cube (same shape as the training cube).
type: box
size: [0.2, 0.2, 0.2]
mass: 0.5
