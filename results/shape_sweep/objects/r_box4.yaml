# shape_sweep.py, seed 20261217
type: box
size: [0.0733, 0.0421, 0.203]
mass: 1.2406
