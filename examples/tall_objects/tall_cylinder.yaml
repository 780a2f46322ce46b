# Tall objects (test set): a cylinder 0.40 m tall, r 0.10 m.
type: cylinder
radius: 0.10
height: 0.40
mass: 0.7
