# The second training object (flat + curved contact models): a cylinder
# of radius 0.09 m — 10 % thinner than the test cylinder (0.1 m), so that the test
# cylinder is not its twin — and the training cube's height (0.2 m) and mass (0.5 kg).
type: cylinder
radius: 0.09
height: 0.2
mass: 0.5
