# Validation only (the flat set's extra training object; never a test object): a narrow, tall box.
type: box
size: [0.30, 0.10, 0.22]
mass: 0.6
