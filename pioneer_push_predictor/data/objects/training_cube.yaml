# The paper's training object: a 0.2 m cube of 0.5 kg.
type: box
size: [0.2, 0.2, 0.2]
mass: 0.5
