# The smallest lab file camplace accepts: everything not given here has a default
# (see docs/config.md).  Lengths are metres.
room:          # the laboratory volume [m], in the C3D's coordinates
  x: [-2.0, 8.0]
  y: [-3.0, 5.0]
  z: [0.0, 3.0]
grid:
  cell: 0.01   # [m]
markers:
  radius: 0.007  # [m]
