# Equilateral triangular prism, side 0.2 m, height 0.2 m; origin at the centroid.
type: prism
polygon: [[0.11547005, 0.0], [-0.05773503, 0.1], [-0.05773503, -0.1]]
height: 0.2
mass: 0.5
