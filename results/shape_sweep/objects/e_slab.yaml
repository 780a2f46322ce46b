# shape_sweep.py, seed 20261217
type: box
size: [0.02, 0.3, 0.3]
mass: 0.5
