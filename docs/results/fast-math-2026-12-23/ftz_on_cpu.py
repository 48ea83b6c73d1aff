import os, sys, time, numpy as np, warp as wp
sys.path.insert(0, os.getcwd())
snip = """
unsigned int csr = __builtin_ia32_stmxcsr();
if (mode == 1) csr |= 0x8040u; else csr &= ~0x8040u;
__builtin_ia32_ldmxcsr(csr);
"""
@wp.func_native(snip)
def set_ftz(mode: int): ...

@wp.kernel(enable_backward=False)
def ftz_kernel(mode: int, x: wp.array(dtype=float), y: wp.array(dtype=float)):
    set_ftz(mode)
    y[0] = x[0] * x[1]

x = wp.array(np.array([1e-30, 1e-10], np.float32), device="cpu")
y = wp.zeros(1, dtype=float, device="cpu")
mode = int(os.environ.get("FTZ", "1"))
wp.launch(ftz_kernel, 1, inputs=[mode, x, y], device="cpu")
wp.launch(ftz_kernel, 1, inputs=[mode, x, y], device="cpu")
print("FTZ", mode, "1e-30*1e-10 =", y.numpy()[0])
import lpcsg
from snakewarp.controller import angle_table
from snakewarp.fitness import fitness
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig
g = lpcsg.Grammar.from_file("grammars/snake.bnf")
trees = lpcsg.ramped_half_and_half(g, np.random.default_rng(0), 2000, 6, 12)
s = SnakeConfig(self_static_friction=os.environ.get("FM_HOLD", "0") == "1")
t = angle_table([lpcsg.phenotype(x) for x in trees], s)
t0 = time.time()
f = fitness(simulate(t, s, device="cpu", threads=1).com, s)
a = np.load("nohold0.npy" if not s.self_static_friction else "cpu0.npy")
r = lambda x: np.argsort(np.argsort(x, kind="stable"), kind="stable")
print(f"FTZ={mode} hold={s.self_static_friction}: median {np.median(f):.3f} mean {f.mean():.3f} "
      f"rank corr {np.corrcoef(r(a), r(f))[0, 1]:.3f} ({time.time() - t0:.0f} s)")
np.save(f"/tmp/fmout/ftz{mode}.npy", f)
