# shape_sweep.py, seed 20261217
type: box
size: [0.3984, 0.1416, 0.1698]
mass: 1.8911
