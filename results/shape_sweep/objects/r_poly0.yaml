# shape_sweep.py, seed 20261217
type: prism
polygon: [[-0.0973, 0.0922], [-0.0053, -0.1401], [0.1496, -0.024], [0.0024, 0.1328]]
height: 0.3319
mass: 0.2237
