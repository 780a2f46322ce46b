# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.03
height: 0.5
mass: 0.3
