"""Whether Warp's CPU build fuses a product and a sum written in one C++ expression (a native
snippet's ``a * b + c``) into one rounding: on a = b = 1 + 2^-12, c = -(1 + 2^-11) the two
roundings give 0, one fused rounding 2^-24.

    python fused_check.py   # this machine: "native a*b+c: 0.0" (not fused)
"""
import numpy as np
import warp as wp


@wp.func_native("""return a * b + c;""")
def mad(a: float, b: float, c: float) -> float: ...


@wp.kernel(enable_backward=False)
def k(x: wp.array(dtype=float), out: wp.array(dtype=float)):
    out[0] = mad(x[0], x[1], x[2])


a = np.float32(1 + 2**-12)
c = np.float32(-(1 + 2**-11))
x = wp.array(np.array([a, a, c], np.float32), dtype=float, device="cpu")
out = wp.zeros(1, dtype=float, device="cpu")
wp.launch(k, 1, inputs=[x, out], device="cpu")
print("native a*b+c:", out.numpy()[0], "two roundings:", np.float32(a * a) + c,
      "one:", np.float64(a) * np.float64(a) + np.float64(c))
