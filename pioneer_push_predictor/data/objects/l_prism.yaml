# A non-convex L-shaped prism (0.3 x 0.3 m footprint, arms 0.12 m wide), 0.2 m tall.
# MuJoCo collides convex hulls: the simulator splits it into convex pieces.
type: prism
polygon: [[-0.15, -0.15], [0.15, -0.15], [0.15, -0.03], [-0.03, -0.03], [-0.03, 0.15],
          [-0.15, 0.15]]
height: 0.2
mass: 0.5
