# shape_sweep.py, seed 20261217
type: box
size: [0.05, 0.05, 0.05]
mass: 0.2
