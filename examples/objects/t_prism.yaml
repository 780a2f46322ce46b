# Not in the library: a non-convex T-shaped prism, 0.26 m bar, 0.10 m stem, 0.16 m tall.
type: prism
polygon: [[-0.05, 0.05], [-0.05, -0.15], [0.05, -0.15], [0.05, 0.05], [0.13, 0.05],
          [0.13, 0.11], [-0.13, 0.11], [-0.13, 0.05]]
height: 0.16
mass: 0.5
