# W-Climbot: the biped climbing robot of seed 000 (§2, §6.1, Fig. 1; its refs [5, 6]:
# Guan et al., the W-Climbot / Climbot modular robots of South China University of Technology).
#
# Chain I-T-T-T-I between two suction modules A and B: joint 1 (I) turns about module A's
# normal, joints 2-4 (T) are three parallel pitch joints, joint 5 (I) turns about module B's
# normal.  Lengths in metres, angles in degrees.  See docs/formats-robot.md for the frames.
#
# WHERE THE NUMBERS COME FROM.  Seed 000 gives the mechanism (five joint modules, two suction
# modules, Fig. 1 schematic) but no dimensions, and its cited papers are not in this
# repository.  Every dimension below is therefore a STATED ASSUMPTION sized from the
# photograph of Fig. 1 (two suction modules roughly a third of a link long, two long links
# of similar length, a climbing stride of "roughly one glass module"), rounded to 5 mm /
# 5 degrees.  Replace them with a measured robot file (`bimclimb plan --robot R.yaml`).
schema_version: "1.1.0"
name: W-Climbot
chain: I-T-T-T-I
kinematics:
  d_a: 0.20      # module A cup centre -> joint-2 axis, along A's normal (suction module 0.08 + I module 0.12; assumption)
  l_2: 0.40      # joint-2 axis -> joint-3 axis (first long link; assumption from Fig. 1 proportions)
  l_3: 0.40      # joint-3 axis -> joint-4 axis (second long link, same module type; assumption)
  d_b: 0.20      # joint-4 axis -> module B cup centre (mirror of d_a; assumption)
joints:          # limits in degrees (assumptions: I modules +-180, T modules +-150)
  - {name: j1, type: I, lower: -180.0, upper: 180.0}
  - {name: j2, type: T, lower: -150.0, upper: 150.0}
  - {name: j3, type: T, lower: -150.0, upper: 150.0}
  - {name: j4, type: T, lower: -150.0, upper: 150.0}
  - {name: j5, type: I, lower: -180.0, upper: 180.0}
modules:         # A and B are the same suction module
  A: &suction
    cup_radius: 0.075          # sealing lip radius of the suction cup (assumption: 150 mm cup)
    footprint_radius: 0.11     # the module's outline on the glass, a disc (assumption)
    height: 0.08               # module body above the glass (assumption)
    T_camera_end:              # hand-eye of the module's monitoring camera (assumption: the camera sits
      - [1.0, 0.0, 0.0, -0.06] # 0.06 m off the cup axis along the module's x, 0.04 m above the glass,
      - [0.0, -1.0, 0.0, 0.0]  # looking at the wall (optical axis = -z of the module); replace with
      - [0.0, 0.0, -1.0, 0.04] # the calibrated matrix of the real robot)
      - [0.0, 0.0, 0.0, 1.0]
  B: *suction
capsules:        # enclose each trunk link, in that link's frame (see docs/formats-robot.md)
  - {link: 1, p0: [0.0, 0.0, 0.135], p1: [0.0, 0.0, 0.20], radius: 0.055}
  - {link: 2, p0: [0.0, 0.0, 0.0], p1: [0.0, 0.0, 0.40], radius: 0.045}
  - {link: 3, p0: [0.0, 0.0, 0.0], p1: [0.0, 0.0, 0.40], radius: 0.045}
  - {link: 4, p0: [0.0, 0.0, 0.0], p1: [0.0, 0.0, 0.065], radius: 0.055}
planning:
  pre_suction_offset: 0.06   # §6.1: the pre-suction point is the foothold offset along the wall normal by this (assumption)
  clearance: 0.01            # minimum distance kept from frames, obstacles and walls (assumption)
  edge_margin: 0.01          # cup lip kept this far inside the glass edge (assumption)
  reach_margin: 0.02         # kept from the full stretch when choosing a step, so that a foothold corrected
                             # from a base a few cm off (eq. 17) is still reachable (assumption: about 2x the
                             # base error bench/simulate.py measures)
