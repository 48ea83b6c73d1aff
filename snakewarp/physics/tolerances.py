"""The physics' stated tolerances (README.md, "Evidence"), for the default robot (15 spheres of
50 mm radius, 1.5 m, 2 N m servos): what the tests assert, and what bench/robustness.py and
bench/adversary.py check many more tables against."""

#: fastest sphere (m/s) under any angle table: a runaway goes far beyond (hundreds of m/s)
MAX_SPEED_M_S = 10.0
#: kinetic + gravitational energy (J); the straight pose at rest has 1.84 J, the servos' work
#: keeps gaits under 30
MAX_ENERGY_J = 100.0
#: deepest overlap (m) with the ground, a box or another segment: 10 % of the sphere radius
PENETRATION_M = 0.005
#: furthest past a joint limit (rad) under bang-bang and random tables
JOINT_EXCESS_RAD = 0.1
#: furthest past a joint limit (rad) for the reference gaits
GAIT_JOINT_EXCESS_RAD = 0.02
