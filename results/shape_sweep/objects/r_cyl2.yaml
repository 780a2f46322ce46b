# shape_sweep.py, seed 20261217
type: cylinder
radius: 0.1521
height: 0.2321
mass: 1.784
