# The example gait lab: the room around the walkway of examples/trials, whose ten cameras
# are in gait-lab.xcp (a Vicon calibration written by examples/make_calibration.py; the
# same cameras as gait-lab.qca.txt and gait-lab.mcal).  Reference: docs/config.md.

name: example gait lab
up: z

room:                    # [m]
  x: [-2.5, 7.0]
  y: [-3.5, 4.5]
  z: [0.0, 3.2]

volume:                  # the capture volume around the walkway and the stairs [m]
  x: [-0.2, 4.5]
  y: [-0.3, 1.3]
  z: [0.0, 2.4]

camera:                  # the lens of any new camera: the same 60° x 34° as the lab's (gait-lab.xcp)
  fov: [60.0, 34.1]

grid:
  cell: 0.05             # 5 cm cells: a quick example (1 cm for a real study)

mounting:
  surfaces: [x_min, x_max, y_min, y_max]
  height: [2.0, 3.0]
  spacing: 0.2
  setback: 0.1           # wall brackets: a camera's centre 10 cm in front of the wall, as the lab's ten are

separation:              # ten cameras round the walkway (gait-lab.xcp): 10 x 30 degrees fits in 360
  min_deg: 30
