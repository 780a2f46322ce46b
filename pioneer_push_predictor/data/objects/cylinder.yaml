# The paper's cylinder: radius 0.1 m, height 0.2 m.
type: cylinder
radius: 0.1
height: 0.2
mass: 0.5
