# shape_sweep.py, seed 20261217
type: prism
polygon: [[-0.1333, -0.1333], [0.1667, -0.1333], [0.1667, -0.0333], [-0.0333, -0.0333], [-0.0333, 0.1667], [-0.1333, 0.1667]]
height: 0.15
round_radius: 0.02
round_vertices: [0, 1, 2, 4, 5]
mass: 0.7
