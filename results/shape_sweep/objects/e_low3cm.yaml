# shape_sweep.py, seed 20261217
type: box
size: [0.2, 0.2, 0.03]
mass: 0.5
