"""bench/cpu_lines.py reads callgrind's per-instruction costs and Warp's generated C++."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

from bench.cpu_lines import python_lines, self_costs  # noqa: E402

#: a callgrind --dump-instr=yes profile in its compressed form: a named library function, the
#: JIT'd kernel (named by its address only) that calls it, relative and repeated addresses
PROFILE = """version: 1
positions: instr line
events: Ir
ob=(1) /usr/lib/libm.so.6
fl=(1) s_atanf.c
fn=(10) atanf
0x7000 12 30
+4 13 30

ob=(2) ???
fl=(2) ???
fn=(20) 0x00000000271a1100
0x271a1100 0 8
+2 0 8
* 0 5
calls=8 0x7000
+3 0 60
+3 0 16
fn=(30) 0x0000000010656000
0x10656000 0 1
"""

#: Warp's generated C++: a function's file and line, then its statements' comments
CPP = """// /work/main/snakewarp/physics/_kernels.py:125
static CUDA_CALLABLE wp::vec3 chain_axis_in_0(wp::quat var_qa, wp::quat var_qb)
{
    //---------
    // forward
    // def chain_axis_in(qa: wp.quat, qb: wp.quat) -> wp.vec3:                          <L 126>
    // return wp.quat_rotate_inv(qa, wp.quat_rotate(qb, wp.vec3(1.0, 0.0, 0.0)))         <L 128>
    var_0 = wp::quat_rotate(var_qb, var_1);
}
"""


def test_the_kernel_is_the_costliest_unnamed_function_without_its_calls(tmp_path):
    path = tmp_path / "callgrind.out"
    path.write_text(PROFILE)
    start, costs = self_costs(str(path))
    assert start == 0x271A1100
    assert costs == {0: 8, 2: 13, 8: 16}  # the call line's 60 (inclusive) left out


def test_generated_lines_map_to_the_python_they_came_from(tmp_path):
    path = tmp_path / "k.cpp"
    path.write_text(CPP)
    rows = python_lines(str(path))
    assert rows[1] == ("_kernels.py", 125, "")
    assert rows[8] == ("_kernels.py", 128, "return wp.quat_rotate_inv(qa, wp.quat_rotate(qb, "
                                           "wp.vec3(1.0, 0.0, 0.0)))")
