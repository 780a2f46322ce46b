description: >
  Unevenly filled objects on soft contacts: the centre of mass up to 4 cm off centre
  (twice the perturbed world's), softer ground and bumper contacts (time constant
  30-60 ms, wider impedance width) and more spin resistance. Masses and frictions as
  in the perturbed world, and its camera.
hidden:
  com_horizontal: 0.04
  torsion: [0.005, 0.015]
  time_constant: [0.03, 0.06]
  width: [0.002, 0.01]
camera: perturbed
