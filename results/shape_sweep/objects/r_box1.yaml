# shape_sweep.py, seed 20261217
type: box
size: [0.2364, 0.2089, 0.153]
mass: 0.8958
