# Tall objects (test set): a box taller than the camera sees over from a low mount.
type: box
size: [0.22, 0.18, 0.45]
mass: 0.8
