# shape_sweep.py, seed 20261217
type: box
size: [0.5, 0.5, 0.5]
mass: 2.0
