# The nine reference gaits with the default servos and with 25x their torque at 10, 20 and 80
# substeps (audited: the worst of every substep). From the root:
#   python docs/results/cpu-2026-12-25e/strong_servos_gaits.py
import numpy as np

from snakewarp.gaits import REFERENCE_GAITS
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig

for torque in (2.0, 50.0):
    print(f"max_torque_nm={torque}")
    for sub in (10, 20, 80):
        s = SnakeConfig(max_torque_nm=torque, substeps=sub)
        r = simulate(np.stack([g(s) for g in REFERENCE_GAITS.values()]), s, audit=True)
        v = np.linalg.norm(r.com[:, -1, :2] - r.com[:, 0, :2], axis=1) / (
            s.n_steps * s.dt_control_s)
        print(f"  {sub:3d} substeps: speed m/s " + " ".join(f"{x:.3f}" for x in v)
              + f" | fastest sphere {r.max_speed_m_s.max():.1f} m/s, most J "
              f"{r.energy_j.max():.1f}, overlap {1e3 * r.max_penetration_m.max():.2f} mm, "
              f"excess {1e3 * r.max_joint_excess_rad.max():.1f} mrad")
print(list(REFERENCE_GAITS))
