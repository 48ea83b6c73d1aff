# A custom scene for `snakewarp evolve --scene scenes/corridor_with_steps.yaml` (or `replay --scene`).
# Boxes are axis-aligned: min and max corners (x, y, z) in metres. The default snake (15 spheres of
# 5 cm radius, 1.5 m long) starts straight along x, centre of mass at the origin, on the ground z = 0.
# This one: a corridor 0.3 m wide along x, walls 0.1 m high, with three low steps across it ahead
# of the head and behind the tail. Use it with `--fitness tunnel` (travel along the corridor).
boxes:
  - {min: [-6.0,  0.15, 0.0], max: [6.0,  0.25, 0.1]}   # left wall
  - {min: [-6.0, -0.25, 0.0], max: [6.0, -0.15, 0.1]}   # right wall
  - {min: [ 1.2, -0.15, 0.0], max: [1.3,  0.15, 0.02]}  # steps ahead of the head
  - {min: [ 2.2, -0.15, 0.0], max: [2.3,  0.15, 0.03]}
  - {min: [-1.3, -0.15, 0.0], max: [-1.2, 0.15, 0.02]}  # and behind the tail
  - {min: [-2.3, -0.15, 0.0], max: [-2.2, 0.15, 0.03]}
