# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.1032
height: 0.0972
mass: 0.9733
