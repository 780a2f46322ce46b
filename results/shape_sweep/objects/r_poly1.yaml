# shape_sweep.py, seed 20261217
type: prism
polygon: [[-0.0209, 0.096], [-0.099, -0.0432], [0.0811, -0.0486], [0.1182, -0.0215]]
height: 0.2624
round_radius: 0.01
mass: 1.6612
