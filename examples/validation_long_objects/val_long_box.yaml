# Validation only (the flat set's extra training object; never a test object): a long box.
type: box
size: [0.36, 0.12, 0.16]
mass: 0.8
