# shape_sweep.py, seed 20261217
type: box
size: [0.3534, 0.1107, 0.4847]
mass: 1.6029
