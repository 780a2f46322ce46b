# The triangular prism with one vertical edge (vertex 0) rounded, radius 0.03 m.
type: prism
polygon: [[0.11547005, 0.0], [-0.05773503, 0.1], [-0.05773503, -0.1]]
height: 0.2
round_radius: 0.03
round_vertices: [0]
mass: 0.5
