# Validation only (the flat set's extra training object; never a test object): a low bar.
type: box
size: [0.44, 0.09, 0.12]
mass: 0.7
