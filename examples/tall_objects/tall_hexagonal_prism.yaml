# Tall objects (test set): a hexagonal prism, 0.11 m circumradius, 0.50 m tall.
type: prism
polygon: [[0.11, 0.0], [0.055, 0.09526], [-0.055, 0.09526], [-0.11, 0.0], [-0.055, -0.09526],
          [0.055, -0.09526]]
height: 0.50
mass: 0.9
