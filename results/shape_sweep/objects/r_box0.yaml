# shape_sweep.py, seed 20261217
type: box
size: [0.0997, 0.0441, 0.4583]
mass: 0.4558
