# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.0619
height: 0.1879
mass: 0.7792
