# Validation only (never a test object): a regular pentagonal prism, 0.12 m circumradius,
# 0.2 m tall, 0.5 kg.
type: prism
polygon: [[0.12, 0.0], [0.03708, 0.11413], [-0.09708, 0.07053], [-0.09708, -0.07053],
          [0.03708, -0.11413]]
height: 0.2
mass: 0.5
