# The flat model set's extra training object (the improved predictors only): a long box,
# 0.40 x 0.14 x 0.18 m, 0.8 kg. Pushed on an end its centre lies 20 cm behind the face,
# on a long side 7 cm: depths the training cube (10-14 cm) never shows. Its proportions
# differ from every test and validation box (the real-robot rows' large box is
# 0.35 x 0.16 x 0.15 m).
type: box
size: [0.40, 0.14, 0.18]
mass: 0.8
