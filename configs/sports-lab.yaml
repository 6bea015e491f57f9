# A sports biomechanics laboratory: a 20 m x 12 m x 6 m hall with a running lane along X,
# force plates in the middle of it and room to jump and cut.
#
# Coordinates are the C3D's own: Z up, running along +X, the origin on the floor at the
# corner of the force plates.  Cameras sit high on the walls and on a lighting truss
# hung 0.4 m below the ceiling.  Reference for every key: docs/config.md.

name: sports lab
up: z

room:                    # the hall [m]
  x: [-8.0, 12.0]        # 20 m along the running lane
  y: [-6.0, 6.0]         # 12 m across it
  z: [0.0, 6.0]          # 6 m to the ceiling

volume:                  # running, jumping and cutting volume [m]
  x: [-4.0, 8.0]         # 12 m of lane: acceleration, plates, deceleration
  y: [-2.5, 2.5]         # 5 m wide for side-steps and cuts
  z: [0.0, 3.0]          # jump height plus raised arms
  map: true              # also map the volume's faces: where markers merge close to the athlete

grid:
  cell: 0.02             # 2 cm cells: this room has 3.2 times the wall area of the gait lab

markers:
  radius: 0.0095         # 19 mm markers, easier to see across a big volume [m]
  radius_overrides:
    "*TOE": 0.007        # 14 mm on the shoe, where big markers get knocked off
  zero_is_gap: true

mounting:
  surfaces: [walls, ceiling]   # 'walls' is all four walls; the ceiling is the truss plane
  height: [2.5, 6.0]     # above ball strikes and equipment [m]; up to 6.0 keeps the ceiling in
  spacing: 0.4           # candidate grid [m]: 40 cm in this big hall keeps many-camera solves to a minute or two
  setback: 0.15          # clamps and brackets [m]
  tiers:                 # rings for many cameras (docs/many-cameras.md): 12 at 35 degrees need two or more
    - [2.5, 4.0]         # low wall ring [m]
    - [4.0, 5.6]         # high wall ring, below the truss [m]
    - ceiling            # the lighting truss: its own ring
  exclude:
    - name: roller door
      surface: x_max
      y: [-2.0, 2.0]
      z: [null, 4.5]
    - name: scoreboard
      surface: y_max
      x: [-1.5, 1.5]
      z: [3.0, 4.5]
    - name: clerestory windows     # sunlight blinds the cameras that face them, too
      surface: y_min
      z: [4.8, null]
    - name: air duct
      surface: ceiling
      x: [1.0, 2.2]

cameras:                 # the cameras the lab has now: 8 in the low wall ring, 4 in the high one,
                         # 4 on the truss; neighbours of a ring 45-55 degrees apart in azimuth, so
                         # the layout meets separation.min_deg within each ring
  # low ring, 2.8 m up on brackets with cabling (below the scoreboard and the windows)
  - {name: w1, position: [11.85, 4.0, 2.8], surface: x_max}
  - {name: w2, position: [4.5, 5.85, 2.8], surface: y_max}
  - {name: w3, position: [-0.5, 5.85, 2.8], surface: y_max}
  - {name: w4, position: [-7.85, 4.0, 2.8], surface: x_min}
  - {name: w5, position: [-7.85, -4.0, 2.8], surface: x_min}
  - {name: w6, position: [-0.5, -5.85, 2.8], surface: y_min}
  - {name: w7, position: [4.5, -5.85, 2.8], surface: y_min}
  - {name: w8, position: [11.85, -4.0, 2.8], surface: x_max}
  # high ring, on clamps, free to move: the end walls at 5 m, the long walls at 4.5 m (below the windows)
  - {name: e1, position: [-7.85, 0.8, 5.0], surface: x_min}   # beside the roof column
  - {name: e2, position: [2.0, 5.85, 4.5], surface: y_max}
  - {name: e3, position: [11.85, 0.0, 5.0], surface: x_max}
  - {name: e4, position: [2.0, -5.85, 4.5], surface: y_min}
  # lighting truss 0.4 m below the ceiling: clamps slide along it
  - {name: t1, position: [-2.0, -2.0, 5.6], surface: ceiling}
  - {name: t2, position: [-2.0, 2.0, 5.6], surface: ceiling}
  - {name: t3, position: [6.0, -2.0, 5.6], surface: ceiling}
  - {name: t4, position: [6.0, 2.0, 5.6], surface: ceiling}

target: [2.0, 0.0, 1.0]  # aim at the force plates, 1 m up (the volume's centre is 1.5 m up)

separation:
  min_deg: 35            # up to 10 cameras: every pair 35 degrees apart (3d); more: 35 degrees within a ring
  measure: 3d            # full angle between lines of sight: truss and wall cameras differ in elevation
  min_sight_deg: 15      # with the rings: any two lines of sight at least 15 degrees apart

trials:
  weights:
    "sprint*": 1.0
    "cmj*": 1.0          # countermovement jumps
    "cut*": 2.0          # side-step cuts: the trials where markers are lost most
  normalise: true

body:
  template: auto         # segments for the marker set of each trial; none = merges only
  segments:              # a bigger trunk for athletes in padding (replaces the template's trunk, if named so)
    - name: trunk
      from: [C7, CLAV]   # each end: the mean of these markers in that frame
      to: [LASI, RASI, LPSI, RPSI]
      radius: 0.17       # [m]

obstacles:               # static, in lab coordinates [m]
  - name: treadmill deck             # in the corner, out of the running lane
    box: {x: [8.5, 11.0], y: [-5.6, -4.6], z: [0.0, 0.25]}
  - name: treadmill console
    box: {x: [10.8, 11.0], y: [-5.6, -4.6], z: [0.25, 1.4]}
  - name: roof column                # the hall's steel column by the x_min wall
    cylinder: {centre: [-7.7, 0.0], radius: 0.3, z: [0.0, 6.0]}
