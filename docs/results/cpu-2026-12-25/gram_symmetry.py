"""D_j (chain_gram) on random blocks: how many entries below the diagonal of rows 0-3 differ from
their mirror images. From the repository root:

    PYTHONPATH=. python docs/results/cpu-2026-12-25/gram_symmetry.py
"""
import numpy as np, warp as wp
wp.config.quiet = True
from snakewarp.physics import _kernels as k

@wp.kernel(enable_backward=False)
def grams(ra: wp.array2d(dtype=wp.vec3), rb: wp.array2d(dtype=wp.vec3),
          g: wp.array2d(dtype=wp.mat33), ll: wp.array2d(dtype=wp.mat33),
          la: wp.array2d(dtype=wp.mat33), aa: wp.array2d(dtype=wp.mat33),
          d: wp.array2d(dtype=wp.spatial_matrix), b: wp.array2d(dtype=wp.spatial_matrix),
          n_joints: int):
    s = wp.tid()
    c = wp.mat33(0.0)
    for j in range(n_joints):
        k.chain_gram(ra, rb, g, ll, la, aa, d, b, s, j, True, False, True, c, c, c, c)

rng = np.random.default_rng(4)
n = 14
P = 64
w = rng.normal(size=(3, P, n + 1, 3, 3))
w[0] = w[0] @ np.swapaxes(w[0], -1, -2)
w[2] = w[2] @ np.swapaxes(w[2], -1, -2)
w[1, :, ::2] = 0.0
f = lambda a, t: wp.array(a.astype(np.float32), dtype=t, device="cpu")
arr = [f(rng.normal(size=(P, n, 3)) * 0.025, wp.vec3), f(rng.normal(size=(P, n, 3)) * 0.025, wp.vec3),
       f(rng.normal(size=(P, n, 3, 3)), wp.mat33)] + [f(w[q], wp.mat33) for q in range(3)]
d = wp.zeros((P, n), dtype=wp.spatial_matrix, device="cpu")
b = wp.zeros((P, n), dtype=wp.spatial_matrix, device="cpu")
wp.launch(grams, dim=P, device="cpu", inputs=[*arr, d, b, n])
d = d.numpy()
low = np.tril_indices(4, -1)
diff = d[..., low[0], low[1]] != d[..., low[1], low[0]]
print("rows 0-3 lower entries differing from their mirror:", diff.mean())
