# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.025
height: 0.06
mass: 0.2
