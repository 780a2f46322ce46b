# The paper's cuboid test object, 0.2 x 0.2 x 0.3 m (0.3 m tall).
type: box
size: [0.2, 0.2, 0.3]
mass: 0.5
