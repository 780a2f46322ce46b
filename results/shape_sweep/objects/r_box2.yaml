# shape_sweep.py, seed 20261217
type: box
size: [0.3725, 0.152, 0.308]
mass: 1.4468
