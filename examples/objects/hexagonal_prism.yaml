# Not in the library: a regular hexagonal prism, 0.12 m circumradius, 0.18 m tall.
type: prism
polygon: [[0.12, 0.0], [0.06, 0.10392], [-0.06, 0.10392], [-0.12, 0.0], [-0.06, -0.10392],
          [0.06, -0.10392]]
height: 0.18
mass: 0.6
