# shape_sweep.py, seed 20261217
type: prism
polygon: [[-0.0501, 0.0745], [0.0194, -0.0959], [0.0891, -0.0343], [0.0026, 0.0897]]
height: 0.4
round_radius: 0.01
mass: 1.9768
