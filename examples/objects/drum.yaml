# Not in the library: a short, wide cylinder (r 0.14 m, h 0.12 m).
type: cylinder
radius: 0.14
height: 0.12
mass: 0.5
