description: >
  Light objects on a slippery floor, pushed by a hard bumper: empty plastic or
  cardboard (0.1-0.3 kg) on polished stone or waxed wood, a hard plastic bumper
  face. Every friction range lies below the perturbed world's. The camera is the
  nominal one (the default mount, the nominal depth noise).
hidden:
  mass: [0.1, 0.3]
  ground_friction: [0.08, 0.15]
  bumper_friction: [0.1, 0.2]
camera: nominal
