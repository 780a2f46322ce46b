description: >
  Heavier objects on a grippier floor, pushed by a grippier bumper: full boxes and
  crates (1.5-4 kg) on carpet or rubber feet, a soft rubber bumper face. Every range
  is outside the perturbed world's or reaches past it. The camera is the perturbed
  world's (random mount, noisier quantised depth).
hidden:
  mass: [1.5, 4.0]
  ground_friction: [0.35, 0.6]
  bumper_friction: [0.5, 0.9]
  torsion: [0.002, 0.01]
camera: perturbed
