# The gait lab (configs/gait-lab.yaml) with a ceiling truss: for 10 to 20 cameras in two wall
# rings and on the truss (docs/many-cameras.md).  Everything else is the gait lab's.
# A clinical gait laboratory: a 10 m x 8 m x 3 m room with a walkway along X.
#
# Coordinates are the C3D's own, in the convention of most gait labs: Z up, walking
# along +X, the origin on the floor at the corner of the first force plate, a third of
# the way along the walkway.  Typical clinical walks (the c3d.org samples,
# Qualisys and Vicon clinical trials) have their markers between x = -2.7 and 4.0 m,
# y = -0.6 and 1.3 m, and below z = 1.8 m: this room and capture volume enclose them.
# Reference for every key: docs/config.md.

name: clinical gait lab with a ceiling truss
up: z

room:                    # the laboratory volume [m] (wall to wall, floor to ceiling)
  x: [-4.0, 6.0]         # 10 m along the walkway
  y: [-4.0, 4.0]         # 8 m across it
  z: [0.0, 3.0]          # 3 m to the ceiling

volume:                  # the motion-capture volume around the walkway [m]
  x: [-2.0, 4.0]         # 6 m of walkway: about three strides, force plates in the middle
  y: [-0.7, 1.3]         # 2 m wide, walkway centred near y = 0.3
  z: [0.0, 2.0]          # a standing adult with head markers
  map: false             # true also maps the capture volume's six faces (paper, Fig. 1)

grid:
  cell: 0.01             # map cell side [m]: 1 cm gives about 2.7 M cells here

markers:
  radius: 0.007          # 14 mm markers on the body [m]
  radius_overrides:      # label glob: radius [m]; the first matching glob wins
    "*TOE": 0.0048       # 9.5 mm forefoot markers (quote globs that start with *)
    "*MT?": 0.0048
  include: []            # [] = every real marker in the file
  exclude:               # virtual points some pipelines save among the markers
    - "CentreOfMass*"
  zero_is_gap: true      # samples at exactly (0, 0, 0) are gaps (older Qualisys exports)

# frames: "::2"          # every other frame halves the work; Python slice START:STOP:STEP

mounting:                # where cameras can go
  surfaces: [walls, ceiling]   # the four walls and a truss hung under the ceiling
  height: [1.8, 3.0]     # band above the floor [m]: above heads and doors; 3.0 keeps the ceiling in
  spacing: 0.2           # candidate grid on the walls and the truss [m]: 0.2 keeps many-camera solves quick
  setback: 0.1           # wall bracket: camera centre 10 cm in front of the wall [m]
  tiers:                 # rings for more than 8 cameras at 45 degrees (docs/many-cameras.md) [m]
    - [1.8, 2.35]        # low ring
    - [2.35, 2.9]        # high ring, above the door
    - ceiling            # the truss: its own ring
  exclude:               # no cameras here; an omitted axis is unbounded, null is an open end
    - name: door
      surface: y_min
      x: [2.0, 3.2]
      z: [null, 2.3]     # door and its closer; cameras can still go above it
    - name: control-room window
      surface: y_max
      x: [-0.5, 2.5]
      z: [0.8, 2.4]

cameras:                 # the cameras the lab has now, 2.5 m up on wall brackets: six, so that
                         # every two neighbours are 50-80 degrees apart (separation.min_deg: 45)
  - name: cam1           # end walls, looking along the walkway
    position: [-3.9, 0.3, 2.5]
    surface: x_min
    keep: true           # shares its mount with the frontal video camera: stays
  - name: cam2
    position: [5.9, 0.3, 2.5]
    surface: x_max
    keep: true
  - name: cam3           # the y_min wall (door side), near its ends
    position: [-2.0, -3.9, 2.5]
    surface: y_min
  - name: cam4
    position: [4.0, -3.9, 2.5]
    surface: y_min
  - name: cam5           # the y_max wall (above the control-room window), near its ends
    position: [-2.0, 3.9, 2.5]
    surface: y_max
  - name: cam6
    position: [4.0, 3.9, 2.5]
    surface: y_max

# target: [1.0, 0.3, 1.0] # aim point [m]; the default is the capture-volume centre

separation:
  min_deg: 45            # adjacent cameras at least 45 degrees apart, seen from the target
  measure: azimuth       # horizontal angle; 3d for the full angle between lines of sight
  min_sight_deg: 15      # with the tiers: any two lines of sight at least 15 degrees apart

trials:                  # how trials combine into one composite map
  weights:               # trial-name glob (any case): weight; unmatched trials weigh 1
    "walk*": 1.0         # walk01, Walking 3
    "gait*": 1.0         # Gait - CGM2 1
    "stair*": 2.0        # fewer stair trials (stairs01, Stairs 2), just as important as the walks
  normalise: true        # divide each trial by its frame count: long trials do not dominate

body:                    # the subject's own body hides markers (the main cause of drop-out)
  template: auto         # segments for the marker set of each trial (Plug-in Gait, Helen Hayes, ...); none = merges only
  segments: []           # your own, added to the template's (or replacing one of the same name), e.g.
  #  - name: walking frame
  #    from: [FRAME_FL, FRAME_FR]   # each end: the mean of these markers in that frame
  #    to: [FRAME_BL, FRAME_BR]
  #    radius: 0.03                 # [m]

obstacles:               # static, in lab coordinates [m]: they hide markers and take no cameras
  - name: parallel bars left rail    # rails 0.6 m apart, 0.9 m up, beside the walkway
    box: {x: [-2.0, 1.0], y: [2.45, 2.5], z: [0.85, 0.9]}
  - name: parallel bars right rail
    box: {x: [-2.0, 1.0], y: [3.05, 3.1], z: [0.85, 0.9]}
  - name: stair block                # three steps against the x_max wall, in the corner
    box: {x: [4.8, 6.0], y: [-3.9, -2.7], z: [0.0, 0.7]}
