# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.1099
height: 0.1863
mass: 1.9037
