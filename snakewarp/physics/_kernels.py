"""Warp kernel: the Snakebot as substepped XPBD rigid spheres, one thread (or one block of
``lanes`` threads, ``simulate_kernel``) per snake.

Every thread (block) simulates one snake for the whole trial, looping over control steps and
substeps.
Body state lives in that snake's rows of scratch arrays ``[pop, ...]`` (~20 kB per snake, hot in
the core's cache on CPU). One substep of length h (Mueller et al. 2020, "Detailed rigid body
simulation with extended position based dynamics", with the joint projection done directly):

1. predict: v += g h, x += v h, q += h/2 [w, 0] q (solid spheres: isotropic inertia, no
   gyroscopic term);
2. static contacts: spheres against the ground and the boxes of the scene are pushed out and
   recorded; each body remembers its deepest one;
3. joints: for the whole chain at once, one Newton step of the position constraints (attachment
   of the two spheres at their touching point, twist = 0, servo target or hard limit on the two
   actuated axes) with the block-tridiagonal system J W J^T dlam = -C solved by block Cholesky,
   eliminated from both ends of the chain towards the middle joint.
   A body held by a static contact may not move along its normal, and while static friction
   holds, its contact point may not slide either (its 6x6 inverse mass is projected,
   ``held_inverse_mass``), so joints and contacts do not undo each other and stuck contacts do
   not creep. Torque limits, angle limits, contacts that the joints pull away from and contacts
   whose tangential reaction leaves the static cone are handled by a small active-set loop
   (motor saturation warm-started from the last substep of the same control step; a first
   check that lets contacts go leaves the servo rows for the next one; a check clamps only the
   servos at least halfway from their limit to the worst one). A step that would turn a sphere
   more than ``STEP_TURN_MAX`` is scaled back to it (a damped Newton step). Where that Newton
   step is cut short or leaves a joint more than ``RESOLVE_EXCESS`` past its limit, a second
   one solves the hard rows alone (attachment, twist, limits) from where the first ended, its
   held contacts free to slide (a hard limit outranks friction), as a correction of positions
   that moves the previous positions too (no velocity);
4. self contacts: non-adjacent segments (|i - k| >= 3; |i - k| = 2 cannot touch within the
   joint limits) are pushed apart, equal and opposite, and recorded; then a sphere that ends
   up deeper than ``CATCH_DEPTH`` radii in the ground or a box (driven there within the
   substep, after the contact pass) is pushed back to that depth and recorded as a contact;
   where the catch moved a sphere, the self contacts are pushed apart again and the catch
   repeated (``CATCH_ROUNDS`` at most);
5. velocities from positions; velocity pass: Coulomb friction (static then dynamic, with the
   normal force of the push-out plus the joints' push; between two segments with their own
   coefficients, ``SnakeConfig.self_friction``) and restitution, removing only the
   separation speed that the push-outs themselves created; then the joint stops
   (``joint_stops``): a joint's approach speed to its limit is cut to what reaches the limit in
   the next substep, so the next prediction starts no joint past it.

No position correction acts on one body alone after the joint solve except the momentum-
conserving self-contact push and the ground catch, which acts only on what one substep drove
more than 2.5 mm deep (no reference gait; 14 % of extreme bang-bang tables). An earlier version
held both bodies of a self contact in space (an external anchor for the servos) and put
sticking contact points back after the joints (breaking the joints, which the next substep
repaired with velocity). Constant desired poses curled into the ground or into the chain
itself then gained up to 700 J and slid across the floor (README, "Energy").

Frames: segment ``i`` starts at ``x = ((n-1)/2 - i) * 2r`` with identity orientation, so the chain
axis is body-local +x (towards the head), local z is vertical and local y is horizontal.
Joint ``j`` links segment ``a = j`` (head side) and ``b = j + 1`` at their touching point, local
``(-r,0,0)`` on ``a`` and ``(+r,0,0)`` on ``b``. It is a Cardan (Hooke) joint,
``R_a^T R_b = Rz(h) Ry(v) Rx(twist)`` with twist held at 0: a positive ``h`` (horizontal
actuator) turns the tail side counterclockwise seen from above, a positive ``v`` (vertical
actuator) raises the tail side. The constraint rows use the exact gradients of (h, v, twist),
the dual basis of the Cardan axes (``cardan_rows``).

Servos act as ODE's joint motors: each substep the actuated angle is asked to move to
``angle0 + servo_gain * (desired - angle0) * h`` (``angle0`` at the start of the substep), with
the row's multiplier limited to ``max_torque * h^2`` (an impulse of ``max_torque * h``).

The loops over spheres, joints and the recursion's steps are ``while`` loops: Warp makes a
``range`` of a count known at run time a ``range_t`` that tests its step's sign at every
iteration; as ``while`` loops the CPU kernel makes 8 % fewer instructions, the same bits. The
back substitution's loop alone stays a ``range`` loop: as a ``while`` loop it made one thread a
snake 3 % slower on an H200, where the others cost nothing (physics README, "The masked blocks
where they are read, and while loops", and "The sweeps' loops").
"""

from __future__ import annotations

import functools
from typing import Any

import warp as wp

#: two-index array access as the kernel uses it (every index in range, none negative: no
#: wrapping of negative indices), more specialised than Warp's own templates for
#: ``wp.array2d`` (``array_t``), so that the generated code's ``wp::address`` and
#: ``wp::array_store`` pick it: fewer instructions for each address, and fewer registers to
#: hold them (``simulate_kernel``'s ``lean_index``). ``{offset}`` is the byte offset of
#: element (i, j): ``INDEXING_CPU``'s from unsigned 32x32->64-bit products; ``INDEXING_CUDA``'s
#: one unsigned 32-bit sum, for arrays whose every offset is below 4 GiB
#: (``OFFSET32_LIMIT``; ``_simulate.lean_index`` checks)
INDEXING_SRC = """
namespace wp {{
template <typename T> inline CUDA_CALLABLE T* address(const array_t<T>& buf, int i, int j)
{{
    return reinterpret_cast<T*>(reinterpret_cast<char*>(buf.data) + {offset});
}}
template <typename T> inline CUDA_CALLABLE void array_store(const array_t<T>& buf, int i, int j,
                                                            T value)
{{
    element_store(address(buf, i, j), value, buf, 2);
}}
}}  // namespace wp
"""
INDEXING_CPU = INDEXING_SRC.format(offset="size_t(unsigned(i)) * unsigned(buf.strides[0])"
                                          " + size_t(unsigned(j)) * unsigned(buf.strides[1])")
INDEXING_CUDA = INDEXING_SRC.format(offset="(unsigned(i) * unsigned(buf.strides[0])"
                                           " + unsigned(j) * unsigned(buf.strides[1]))")
#: bytes an element's offset must stay below for ``INDEXING_CUDA`` (2^32)
OFFSET32_LIMIT = 1 << 32
INDEXING = wp.ModuleBuildOptions(extra_cuda_preamble=INDEXING_CUDA,
                                 extra_cpu_preamble=INDEXING_CPU)

wp.set_module_options({"enable_backward": False})

#: contacts remembered per snake between the position and the velocity pass, per segment
CONTACTS_PER_SEGMENT = 6

KIND_MOTOR = wp.constant(0.0)  # actuated axis: equality row towards the servo target
KIND_FREE = wp.constant(1.0)  # dead axis within its limits: no row
KIND_FORCE = wp.constant(2.0)  # saturated motor: fixed lambda = +-tau_max h^2
KIND_LIMIT = wp.constant(3.0)  # axis at its hard limit: equality row at the limit
#: a limit row that pulls its joint towards the limit from further inside than this fraction
#: of the limit (0.2 rad, 79 rad/s at 2.5 ms, where the servos drive at most 31) holds the
#: joint where it is instead
LIMIT_PULL_MAX = wp.constant(0.25)
#: deepest a sphere may end a substep in the ground or a box, as a fraction of its radius:
#: 2.5 mm for the default robot, half the stated tolerance (``tolerances.PENETRATION_M``; the
#: reference gaits reach 0.94 mm, extreme tables reached 5.07 without it, the tunnel's walls 7.7)
CATCH_DEPTH = wp.constant(0.05)
#: a joint the joint solve leaves further past its limit than this (rad) is solved again: the
#: reference gaits' tolerance (a wedge in the tunnel reached 115 mrad with one step, 33 with two,
#: 6.4 since the second moves the previous positions too)
RESOLVE_EXCESS = wp.constant(0.02)
#: the most a Newton step of the joint solve may turn a sphere (rad): a longer step is cut back
#: to it, and the second step completes the hard rows as a correction. The step is exact only to
#: first order; in a wedge (a link jammed across the tunnel, both spheres held sticking) the
#: first step rolled two spheres 0.5 rad along the walls and whipped one to 10.1 m/s. The
#: reference gaits turn a sphere at most 0.12 rad in a step, flat extreme tables 0.124.
STEP_TURN_MAX = wp.constant(0.2)
#: how often the catch and the self contacts' push take turns at most in a substep
CATCH_ROUNDS = wp.constant(2)
COMPLIANCE = wp.constant(1.0e-3)
ONES6 = wp.constant(wp.spatial_vector(1.0, 1.0, 1.0, 1.0, 1.0, 1.0))
#: phases of a substep (and the control-step diagnostics) that
#: ``simulate_kernel(lanes, profile=True)`` times, in order
PHASES = ("diagnostics", "predict", "static_contacts", "joint_rows", "gram", "terms", "recursion",
          "middle", "back_substitution", "active_set", "apply", "self_contacts", "velocities",
          "velocity_pass")
PH_DIAGNOSTICS = wp.constant(0)
PH_PREDICT = wp.constant(1)
PH_STATIC_CONTACTS = wp.constant(2)
PH_JOINT_ROWS = wp.constant(3)
PH_GRAM = wp.constant(4)
PH_TERMS = wp.constant(5)
PH_RECURSION = wp.constant(6)
PH_MIDDLE = wp.constant(7)
PH_BACK_SUBSTITUTION = wp.constant(8)
PH_ACTIVE_SET = wp.constant(9)
PH_APPLY = wp.constant(10)
PH_SELF_CONTACTS = wp.constant(11)
PH_VELOCITIES = wp.constant(12)
PH_VELOCITY_PASS = wp.constant(13)
N_PHASES = wp.constant(len(PHASES))


# ``wp.quat_rotate(q, v)`` of a v along one axis. On the CPU by the products of Warp's formula in
# its order less those by v's zeros: the same bits up to the sign of a zero (as ``skew_mul``),
# 18 of its 36 operations, 14 where the length is 1 (a product by 1 is its factor; 1.9 % fewer
# CPU instructions in all). Its formula, with c = 2 w^2 - 1 and d = 2 (q.v . v):
# v c + q.v d + (q.v x v) w 2. GPUs call Warp's own: NVRTC fuses the products into
# multiply-adds by the expression's shape, so the short form would round otherwise there (and
# saved 1 % of a trial on an H100, within the noise; physics README, "Axis rotations").


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::quat_rotate(q, wp::vec3(a, 0.0f, 0.0f));
#else
const float c = 2.0f * q.w * q.w - 1.0f;
const float d = 2.0f * (q.x * a);
return wp::vec3(a * c + q.x * d, q.y * d + q.z * a * q.w * 2.0f,
                q.z * d - q.y * a * q.w * 2.0f);
#endif
""")
def rotate_x(q: wp.quat, a: float) -> wp.vec3:
    """``wp.quat_rotate(q, (a, 0, 0))`` (m or unitless, as a)."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::quat_rotate(q, wp::vec3(0.0f, a, 0.0f));
#else
const float c = 2.0f * q.w * q.w - 1.0f;
const float d = 2.0f * (q.y * a);
return wp::vec3(q.x * d - q.z * a * q.w * 2.0f, a * c + q.y * d,
                q.z * d + q.x * a * q.w * 2.0f);
#endif
""")
def rotate_y(q: wp.quat, a: float) -> wp.vec3:
    """``wp.quat_rotate(q, (0, a, 0))``."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return wp::quat_rotate(q, wp::vec3(0.0f, 0.0f, a));
#else
const float c = 2.0f * q.w * q.w - 1.0f;
const float d = 2.0f * (q.z * a);
return wp::vec3(q.x * d + q.y * a * q.w * 2.0f, q.y * d - q.x * a * q.w * 2.0f,
                a * c + q.z * d);
#endif
""")
def rotate_z(q: wp.quat, a: float) -> wp.vec3:
    """``wp.quat_rotate(q, (0, 0, a))``."""
    ...


@wp.func
def chain_axis_in(qa: wp.quat, qb: wp.quat) -> wp.vec3:
    """Body b's chain axis (its local x) in body a's frame: R_a^T R_b x, unit."""
    return wp.quat_rotate_inv(qa, rotate_x(qb, 1.0))


@wp.func
def cardan_angles(qa: wp.quat, qb: wp.quat) -> wp.vec3:
    """(horizontal h, vertical v, twist) with R_a^T R_b = Rz(h) Ry(v) Rx(twist)."""
    u1 = rotate_z(qa, 1.0)
    d = chain_axis_in(qa, qb)
    tw = wp.atan2(wp.dot(u1, rotate_y(qb, 1.0)), wp.dot(u1, rotate_z(qb, 1.0)))
    return wp.vec3(wp.atan2(d[1], d[0]), wp.atan2(-d[2], wp.sqrt(d[0] * d[0] + d[1] * d[1])), tw)


@wp.func
def cardan_rows(qa: wp.quat, ang: wp.vec3) -> wp.mat33:
    """World-frame gradients of (h, v, twist) with respect to a rotation of body b (rows): the
    dual basis of the Cardan axes u1 = R_a z, R_a Rz(h) y, R_b x."""
    ch = wp.cos(ang[0])
    sh = wp.sin(ang[0])
    ax = rotate_x(qa, 1.0)
    ay = rotate_y(qa, 1.0)
    u1 = rotate_z(qa, 1.0)
    xf = ax * ch + ay * sh
    yf = ay * ch - ax * sh
    cv = wp.max(wp.cos(ang[1]), 0.1)
    gh = u1 + xf * (wp.sin(ang[1]) / cv)
    gt = xf / cv
    return wp.mat33(gh[0], gh[1], gh[2], yf[0], yf[1], yf[2], gt[0], gt[1], gt[2])


@wp.func_native("""
const float x = r[0], y = r[1], z = r[2];
wp::mat_t<3, 3, float> out;
for (int c = 0; c < 3; ++c) {
    out.data[0][c] = fmaf(y, m.data[2][c], fmaf(-z, m.data[1][c], 0.0f));
    out.data[1][c] = fmaf(-x, m.data[2][c], fmaf(z, m.data[0][c], 0.0f));
    out.data[2][c] = fmaf(x, m.data[1][c], fmaf(-y, m.data[0][c], 0.0f));
}
return out;
""")
def skew_mul(r: wp.vec3, m: wp.mat33) -> wp.mat33:
    """``wp.skew(r) @ m`` by the product's multiply-adds in its order, less those by the skew
    matrix's zeros: 18 of its 27 (the same bits up to the sign of a zero)."""
    ...


@wp.func_native("""
const float x = r[0], y = r[1], z = r[2];
wp::mat_t<3, 3, float> out;
for (int i = 0; i < 3; ++i) {
    out.data[i][0] = fmaf(m.data[i][2], y, fmaf(m.data[i][1], -z, 0.0f));
    out.data[i][1] = fmaf(m.data[i][2], -x, fmaf(m.data[i][0], z, 0.0f));
    out.data[i][2] = fmaf(m.data[i][1], x, fmaf(m.data[i][0], -y, 0.0f));
}
return out;
""")
def mul_skew_t(m: wp.mat33, r: wp.vec3) -> wp.mat33:
    """``m @ wp.transpose(wp.skew(r))`` the same way (``skew_mul``)."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const uint4* src = reinterpret_cast<const uint4*>(wp::address(a, s, j));
wp::mat_t<6, 6, float> out;
unsigned char* dst = reinterpret_cast<unsigned char*>(&out);
for (int k = 0; k < 9; ++k) {
    const uint4 w = src[k];
    memcpy(dst + 16 * k, &w, 16);
}
return out;
#else
return *wp::address(a, s, j);
#endif
""")
def load66(a: wp.array2d(dtype=wp.spatial_matrix), s: int, j: int) -> wp.spatial_matrix:
    """``a[s, j]`` read on a GPU as nine 16-byte words instead of 36 floats (Warp widens only
    the loads of 16-byte elements; words no use needs are not loaded), the same values. For
    the solve's factors and couplings (``j_l``, ``j_x``) and the Gram blocks where the terms
    and the active set read them; the recursion's loads of the masked blocks and the 6-vectors
    stay scalar, where wider loads cost spills (physics README, "Wide loads"). The words are
    aligned: every 6x6 scratch array is an allocation of its own and 144 bytes are nine
    words, whatever the layout's strides (``_simulate.check_wide_aligned``)."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const char* p = reinterpret_cast<const char*>(wp::address(a, s, j));
constexpr int size = static_cast<int>(sizeof(*wp::address(a, s, j)));
constexpr int words = (size + 31) / 32;
constexpr int align = (size & -size) < 32 ? (size & -size) : 32;
#pragma unroll
for (int k = 0; k < words; ++k)
    asm volatile("prefetch.global.L1 [%0];" :: "l"(p + 32 * k));
if (32 - align + size > 32 * words)  // an element that may end in one more sector
    asm volatile("prefetch.global.L1 [%0];" :: "l"(p + size - 1));
#else
if (s < 0 || s >= a.shape[0] || j < 0 || j >= a.shape[1]) {
    printf("snakewarp prefetch: index (%d, %d) outside an array of shape (%d, %d)\\n",
           s, j, a.shape[0], a.shape[1]);
    __builtin_trap();
}
#endif
""")
def prefetch(a: wp.array2d(dtype=Any), s: int, j: int):
    """On a GPU, start fetching ``a[s, j]`` into the L1 cache (every 32-byte sector it may
    span, its array's data on 16-byte words), so that the load that reads it later finds it
    there. A hint: no value changes (``simulate_kernel``'s ``prefetch``). A wrong index would
    change no value and go unseen there, so the CPU build, which fetches nothing, checks the
    index instead and stops the process on one outside the array: the CPU tests of the GPU
    builds catch a prefetch of another element than the one meant to be read."""
    ...


#: a 3x3 block stored as 3x4 (a fourth, unused float a row): 48 bytes, three 16-byte words
#: (the GPU builds' ``b_ll``, ``b_la``, ``b_aa``, ``j_g``; ``simulate_kernel``'s ``padded``)
MAT34 = wp.types.matrix(shape=(3, 4), dtype=float)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const uint4* src = reinterpret_cast<const uint4*>(wp::address(a, s, j));
wp::mat_t<3, 3, float> out;
for (int r = 0; r < 3; ++r) {
    const uint4 w = src[r];
    out.data[r][0] = __uint_as_float(w.x);
    out.data[r][1] = __uint_as_float(w.y);
    out.data[r][2] = __uint_as_float(w.z);
}
return out;
#else
const wp::mat_t<3, 4, float>& m = *wp::address(a, s, j);
wp::mat_t<3, 3, float> out;
for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
        out.data[r][c] = m.data[r][c];
return out;
#endif
""")
def load33(a: wp.array2d(dtype=MAT34), s: int, j: int) -> wp.mat33:
    """The 3x3 block stored padded at ``a[s, j]``, read on a GPU as three 16-byte words
    instead of nine floats (``simulate_kernel``'s ``padded``), the same values."""
    ...


@wp.func
def load33(a: wp.array2d(dtype=wp.mat33), s: int, j: int) -> wp.mat33:  # noqa: F811 (overload)
    """``a[s, j]``: the 3x3 blocks as the CPU stores them."""
    return a[s, j]


@wp.func
def store33(a: wp.array2d(dtype=MAT34), s: int, j: int, m: wp.mat33):
    """``m`` into the padded block ``a[s, j]`` (its fourth column 0)."""
    a[s, j] = MAT34(m[0, 0], m[0, 1], m[0, 2], 0.0, m[1, 0], m[1, 1], m[1, 2], 0.0,
                    m[2, 0], m[2, 1], m[2, 2], 0.0)


@wp.func
def store33(a: wp.array2d(dtype=wp.mat33), s: int, j: int, m: wp.mat33):  # noqa: F811
    """``a[s, j] = m``."""
    a[s, j] = m


@wp.func
def gram_left(
    r1: wp.vec3,
    g1: wp.mat33,
    s1: float,
    t1: float,
    ll: wp.mat33,
    la: wp.mat33,
    aa: wp.mat33,
    skip_zero_la: bool,
):
    """J1 W as its four 3x3 blocks (row-major), ``joint_gram``'s first half."""
    zero = wp.mat33(0.0)
    m1 = ll * s1 - zero * s1
    m2 = la * s1 - skew_mul(r1, aa) * s1
    m3 = zero * t1
    m4 = g1 @ aa * t1
    if not skip_zero_la or la[0, 1] != 0.0 or la[0, 2] != 0.0 or la[1, 2] != 0.0:
        al = wp.transpose(la)
        m1 = ll * s1 - skew_mul(r1, al) * s1
        m3 = g1 @ al * t1
    return m1, m2, m3, m4


@wp.func
def gram_right(
    m1: wp.mat33, m2: wp.mat33, m3: wp.mat33, m4: wp.mat33, r2: wp.vec3, g2: wp.mat33,
    s2: float, t2: float,
) -> wp.spatial_matrix:
    """(J1 W) J2^T from ``gram_left``'s blocks, ``joint_gram``'s second half."""
    aa_out = m1 * s2 - mul_skew_t(m2, r2) * s2
    ab = m2 @ wp.transpose(g2) * t2
    ba = m3 * s2 - mul_skew_t(m4, r2) * s2
    bb = m4 @ wp.transpose(g2) * t2
    out = wp.spatial_matrix()
    for r in range(3):
        for c in range(3):
            out[r, c] = aa_out[r, c]
            out[r, 3 + c] = ab[r, c]
            out[3 + r, c] = ba[r, c]
            out[3 + r, 3 + c] = bb[r, c]
    return out


@wp.func
def joint_gram(
    r1: wp.vec3,
    g1: wp.mat33,
    s1: float,
    t1: float,
    r2: wp.vec3,
    g2: wp.mat33,
    s2: float,
    t2: float,
    ll: wp.mat33,
    la: wp.mat33,
    aa: wp.mat33,
    skip_zero_la: bool,
) -> wp.spatial_matrix:
    """J1 W J2^T for two joint Jacobians acting on the same body, J = [[s I, -s [r]x], [0, t G]]
    (rows: attachment point, then twist, horizontal, vertical), W = [[ll, la], [la^T, aa]] the
    body's inverse mass with its held contact directions taken out (``held_inverse_mass``).
    ``la`` is 0 unless the body's contact sticks (then one of its three off-diagonal pairs is
    not); with ``skip_zero_la`` (a constant: one thread a snake) its products are skipped where
    it is 0, the same bits (a product with 0 gives +0 here). Lanes sharing a snake make them
    always: the branch split them (0.99x at 2,000 snakes on an H200 with it)."""
    m1, m2, m3, m4 = gram_left(r1, g1, s1, t1, ll, la, aa, skip_zero_la)
    return gram_right(m1, m2, m3, m4, r2, g2, s2, t2)


@wp.func
def joint_push(
    r: wp.vec3, g: wp.mat33, s_lin: float, s_ang: float, lam: wp.spatial_vector
) -> wp.spatial_vector:
    """J^T lambda on one body: (linear, angular) position-level impulse."""
    la = wp.vec3(lam[0], lam[1], lam[2])
    lr = wp.vec3(lam[3], lam[4], lam[5])
    ang = wp.cross(r, la) * s_lin + wp.transpose(g) @ lr * s_ang
    return wp.spatial_vector(la[0] * s_lin, la[1] * s_lin, la[2] * s_lin, ang[0], ang[1], ang[2])


@wp.func
def body_push(
    j_ra: wp.array2d(dtype=wp.vec3),
    j_rb: wp.array2d(dtype=wp.vec3),
    j_g: wp.array2d(dtype=Any),
    j_lam: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    i: int,
    n_joints: int,
) -> wp.spatial_vector:
    """Sum of J^T lambda of the (up to two) joints of body i."""
    imp = wp.spatial_vector()
    if i > 0:
        imp = imp + joint_push(j_rb[s, i - 1], load33(j_g, s, i - 1), -1.0, 1.0, j_lam[s, i - 1])
    if i < n_joints:
        imp = imp + joint_push(j_ra[s, i], load33(j_g, s, i), 1.0, -1.0, j_lam[s, i])
    return imp


@wp.func
def held_turn(la: wp.mat33, aa: wp.mat33, imp: wp.spatial_vector) -> wp.vec3:
    """The rotation (rad, world frame) that a (linear, angular) position-level impulse gives a
    body of inverse mass [[ll, la], [la^T, aa]] (``held_inverse_mass``)."""
    return wp.transpose(la) @ wp.vec3(imp[0], imp[1], imp[2]) + aa @ wp.vec3(imp[3], imp[4], imp[5])


@wp.func
def read_rows(d: wp.spatial_matrix) -> wp.spatial_matrix:
    """``d`` (a joint's diagonal block D_j) with 0 below the diagonal of the attachment and
    twist rows (0-3), the entries that the solve of an inner joint never reads: its
    elimination (``gram_minus``) reads the upper triangle, the servo rows' products
    (``servo_rows``, ``mul_servo``) rows and columns 4 and 5; only a joint at an end of the
    chain, whose block is factored as it is (``cholesky66``), reads the lower triangle."""
    out = d
    for r in range(4):
        for c in range(4):
            if c < r:
                out[r, c] = 0.0
    return out


@wp.func
def chain_gram(
    j_ra: wp.array2d(dtype=wp.vec3),
    j_rb: wp.array2d(dtype=wp.vec3),
    j_g: wp.array2d(dtype=Any),
    b_ll: wp.array2d(dtype=Any),
    b_la: wp.array2d(dtype=Any),
    b_aa: wp.array2d(dtype=Any),
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    s: int,
    j: int,
    skip_zero_la: bool,
    carried: bool,
    whole: bool,
    c1: wp.mat33,
    c2: wp.mat33,
    c3: wp.mat33,
    c4: wp.mat33,
):
    """Diagonal block D_j and the block B_j coupling joint j-1 with j (through body j);
    ``skip_zero_la``: ``joint_gram``'s; not ``whole``: D_j without the entries that an inner
    joint's solve never reads (``read_rows``). Returns J_{j,b} W_{j+1} (``gram_left``), with which
    B_{j+1} begins: the call for joint j+1 right after this one passes it back as ``c1``..``c4``
    with ``carried`` instead of computing it again (the same product, so the same bits)."""
    ra = j_ra[s, j]
    rb = j_rb[s, j]
    gj = load33(j_g, s, j)
    n1, n2, n3, n4 = gram_left(rb, gj, -1.0, 1.0, load33(b_ll, s, j + 1),
                               load33(b_la, s, j + 1), load33(b_aa, s, j + 1), skip_zero_la)
    # the same products in both branches; in the second the compiler leaves out those of the
    # entries that ``read_rows`` drops (with n1..n4 made in each branch, their merge cost
    # more than that saves: 1.214e9 CPU instructions against 1.195e9)
    if whole:
        j_d[s, j] = joint_gram(ra, gj, 1.0, -1.0, ra, gj, 1.0, -1.0, load33(b_ll, s, j),
                               load33(b_la, s, j), load33(b_aa, s, j), skip_zero_la) + gram_right(
                                   n1, n2, n3, n4, rb, gj, -1.0, 1.0)
    else:
        j_d[s, j] = read_rows(joint_gram(ra, gj, 1.0, -1.0, ra, gj, 1.0, -1.0,
                                         load33(b_ll, s, j), load33(b_la, s, j),
                                         load33(b_aa, s, j), skip_zero_la) + gram_right(
                                             n1, n2, n3, n4, rb, gj, -1.0, 1.0))
    if j > 0:
        p1, p2, p3, p4 = c1, c2, c3, c4
        if not carried:
            p1, p2, p3, p4 = gram_left(j_rb[s, j - 1], load33(j_g, s, j - 1), -1.0, 1.0,
                                       load33(b_ll, s, j), load33(b_la, s, j),
                                       load33(b_aa, s, j), skip_zero_la)
        j_b[s, j] = gram_right(p1, p2, p3, p4, ra, gj, 1.0, -1.0)
    return n1, n2, n3, n4


# The 6x6 helpers below loop over constant ranges and mask (``if p < k``) instead of looping
# over ``range(k)``: Warp unrolls constant ranges, so every index is a constant and the matrices
# can stay in registers. Same operations in the same order (bit-identical results), 12-15 %
# less CPU time per trial (best of 3, alternating runs on 16 sidewinding snakes).


@wp.func
def cholesky66(a: wp.spatial_matrix) -> wp.spatial_matrix:
    """Lower-triangular L with L L^T = a (a symmetric positive definite), stored with the
    reciprocal 1 / L_kk on the diagonal so that the solves multiply instead of divide."""
    lm = wp.spatial_matrix()
    for k in range(6):
        d = a[k, k]
        for p in range(6):
            if p < k:
                d = d - lm[k, p] * lm[k, p]
        inv = 1.0 / wp.sqrt(wp.max(d, 1.0e-20))
        lm[k, k] = inv
        for r in range(6):
            if r > k:
                v = a[r, k]
                for p in range(6):
                    if p < k:
                        v = v - lm[r, p] * lm[k, p]
                lm[r, k] = v * inv
    return lm


@wp.func
def lower_solve(lm: wp.spatial_matrix, b: wp.spatial_vector) -> wp.spatial_vector:
    """L^-1 b."""
    x = wp.spatial_vector()
    for r in range(6):
        v = b[r]
        for p in range(6):
            if p < r:
                v = v - lm[r, p] * x[p]
        x[r] = v * lm[r, r]
    return x


@wp.func
def upper_solve(lm: wp.spatial_matrix, b: wp.spatial_vector) -> wp.spatial_vector:
    """L^-T b."""
    x = wp.spatial_vector()
    for rr in range(6):
        r = 5 - rr
        v = b[r]
        for p in range(6):
            if p > r:
                v = v - lm[p, r] * x[p]
        x[r] = v * lm[r, r]
    return x


@wp.func
def lower_solve_mat(lm: wp.spatial_matrix, bm: wp.spatial_matrix) -> wp.spatial_matrix:
    """L^-1 B, column by column (``lower_solve`` of each column)."""
    x = wp.spatial_matrix()
    for c in range(6):
        col = lower_solve(
            lm, wp.spatial_vector(bm[0, c], bm[1, c], bm[2, c], bm[3, c], bm[4, c], bm[5, c])
        )
        for r in range(6):
            x[r, c] = col[r]
    return x


@wp.func
def gram_minus(d: wp.spatial_matrix, xm: wp.spatial_matrix) -> wp.spatial_matrix:
    """d - xm^T xm, exploiting symmetry."""
    out = wp.spatial_matrix()
    for r in range(6):
        for c in range(6):
            if c >= r:
                v = d[r, c]
                for k in range(6):
                    v = v - xm[k, r] * xm[k, c]
                out[r, c] = v
                out[c, r] = v
    return out


@wp.func
def servo_peak(peak: float, lam: wp.spatial_vector, kind: wp.vec2) -> float:
    """The larger of ``peak`` and the tracking servos' impulses of a joint's solve (|rows 4
    and 5| of ``lam``)."""
    out = peak
    for k in range(2):
        if kind[k] == KIND_MOTOR:
            out = wp.max(out, wp.abs(lam[4 + k]))
    return out


@wp.func
def span_of(span: wp.vec3i, lo: int, hi: int) -> wp.vec3i:
    """``span`` (the first and last joint whose terms changed, 1 once any did) widened to the
    joints lo..hi."""
    return wp.vec3i(wp.min(span[0], lo), wp.max(span[1], hi), 1)


@wp.func
def couple(
    j_l: wp.array2d(dtype=wp.spatial_matrix),
    j_x: wp.array2d(dtype=wp.spatial_matrix),
    j_y: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    prev: int,
    edge: int,
    coupling: wp.spatial_matrix,
    dm: wp.spatial_matrix,
    rhs: wp.spatial_vector,
):
    """Eliminate the already factored neighbour ``prev`` from a joint's block row: with
    X = L_prev^-1 ``coupling`` (kept in ``j_x[edge]``, the edge between the two), the block
    becomes dm - X^T X and the right-hand side rhs - X^T y_prev."""
    xm = lower_solve_mat(load66(j_l, s, prev), coupling)
    j_x[s, edge] = xm
    return gram_minus(dm, xm), rhs - wp.transpose(xm) @ j_y[s, prev]


@wp.func
def factor(
    j_l: wp.array2d(dtype=wp.spatial_matrix),
    j_y: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
    dm: wp.spatial_matrix,
    rhs: wp.spatial_vector,
):
    """Cholesky factor of joint j's eliminated block and its forward solve."""
    lj = cholesky66(dm)
    j_l[s, j] = lj
    j_y[s, j] = lower_solve(lj, rhs)


@wp.func
def back_solve(
    j_l: wp.array2d(dtype=wp.spatial_matrix),
    j_x: wp.array2d(dtype=wp.spatial_matrix),
    j_y: wp.array2d(dtype=wp.spatial_vector),
    j_lam: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
    edge: int,
    lam_nb: wp.spatial_vector,
) -> wp.spatial_vector:
    """lambda_j = L_j^-T (y_j - X_edge lambda_nb), the neighbour towards the middle known."""
    lam = upper_solve(load66(j_l, s, j), j_y[s, j] - load66(j_x, s, edge) @ lam_nb)
    j_lam[s, j] = lam
    return lam


@wp.func
def recursion_joint(t: int, top: int, bot: int, n_top: int) -> wp.vec2i:
    """(joint, edge to the neighbour already factored) of the recursion's step ``t``: head-side
    joint ``top + t`` while ``t < n_top``, then tail-side joints from ``bot`` down. For
    ``prefetch_step``; the recursion writes the same inline, where this call made the 16-lane
    build 1.8 % slower on an H100 (200 snakes; the same instruction count)."""
    if t >= n_top:
        j = bot - (t - n_top)
        return wp.vec2i(j, j + 1)
    return wp.vec2i(top + t, top + t)


@wp.func
def back_joint(u: int, mid: int) -> wp.vec2i:
    """(joint, edge to the neighbour already solved, towards the middle) of the back
    substitution's step ``u``: head-side joint ``mid - 1 - u`` while ``u < mid``, then
    tail-side joints from ``mid + 1`` on. For ``prefetch_back``; the back substitution writes
    the same inline (``recursion_joint``)."""
    if u >= mid:
        return wp.vec2i(u + 1, u + 1)
    return wp.vec2i(mid - 1 - u, mid - u)


@wp.func
def prefetch_gram(
    j_ra: wp.array2d(dtype=wp.vec3),
    j_rb: wp.array2d(dtype=wp.vec3),
    j_g: wp.array2d(dtype=Any),
    b_ll: wp.array2d(dtype=Any),
    b_la: wp.array2d(dtype=Any),
    b_aa: wp.array2d(dtype=Any),
    b_rel: wp.array2d(dtype=int),
    s: int,
    j: int,
    first_body: bool,
):
    """``prefetch`` what ``chain_gram`` reads for joint j, if its blocks change: its rows and
    the inverse masses of body j + 1 (of body j too with ``first_body``, where no earlier
    iteration of the thread asked for them)."""
    if b_rel[s, j] + b_rel[s, j + 1] > 0:
        prefetch(j_ra, s, j)
        prefetch(j_rb, s, j)
        prefetch(j_g, s, j)
        for b in range(2):
            if b == 1 or first_body:
                prefetch(b_ll, s, j + b)
                prefetch(b_la, s, j + b)
                prefetch(b_aa, s, j + b)


@wp.func
def prefetch_terms(
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    j_c: wp.array2d(dtype=wp.spatial_vector),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    j_fix: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
    n_joints: int,
    first: bool,
):
    """``prefetch`` what the terms of joint j read: D_j, C_j, its mask, B_{j+1} and the fixed
    impulses of j + 1 (B_j and j's own with ``first``)."""
    nxt = wp.min(j + 1, n_joints - 1)
    prefetch(j_d, s, j)
    prefetch(j_c, s, j)
    prefetch(j_mask, s, j)
    prefetch(j_b, s, nxt)
    prefetch(j_fix, s, nxt)
    if first:
        prefetch(j_b, s, j)
        prefetch(j_fix, s, j)


@wp.func
def prefetch_step(
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    j_dm: wp.array2d(dtype=wp.spatial_matrix),
    j_bm: wp.array2d(dtype=wp.spatial_matrix),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    j_rhs: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    step: wp.vec2i,
    n_joints: int,
    stored: bool,
):
    """``prefetch`` what the recursion's step (``recursion_joint``) reads: the joint's
    right-hand side and its masked blocks (stored, or D_j, B_edge and the mask)."""
    j = step[0]
    edge = wp.min(step[1], n_joints - 1)
    prefetch(j_rhs, s, j)
    if stored:
        prefetch(j_dm, s, j)
        prefetch(j_bm, s, edge)
    else:
        prefetch(j_d, s, j)
        prefetch(j_b, s, edge)
        prefetch(j_mask, s, j)


@wp.func
def prefetch_back(
    j_l: wp.array2d(dtype=wp.spatial_matrix),
    j_x: wp.array2d(dtype=wp.spatial_matrix),
    j_y: wp.array2d(dtype=wp.spatial_vector),
    j_kind: wp.array2d(dtype=wp.vec2),
    s: int,
    step: wp.vec2i,
):
    """``prefetch`` what the back substitution's step (``back_joint``) reads."""
    prefetch(j_l, s, step[0])
    prefetch(j_x, s, step[1])
    prefetch(j_y, s, step[0])
    prefetch(j_kind, s, step[0])


@wp.func
def prefetch_push(
    j_ra: wp.array2d(dtype=wp.vec3),
    j_rb: wp.array2d(dtype=wp.vec3),
    j_g: wp.array2d(dtype=Any),
    j_lam: wp.array2d(dtype=wp.spatial_vector),
    b_f: wp.array2d(dtype=float),
    b_n: wp.array2d(dtype=wp.vec3),
    s: int,
    i: int,
    n_joints: int,
    first: bool,
):
    """``prefetch`` what the release check of body i reads: its contact flags and normal,
    ``body_push``'s rows (joint i - 1's gradient and multipliers only with ``first``)."""
    prefetch(b_f, s, 2 * i)
    prefetch(b_n, s, 2 * i)
    if i > 0:
        prefetch(j_rb, s, i - 1)
        if first:
            prefetch(j_g, s, i - 1)
            prefetch(j_lam, s, i - 1)
    if i < n_joints:
        prefetch(j_ra, s, i)
        prefetch(j_g, s, i)
        prefetch(j_lam, s, i)


@wp.func
def prefetch_rows(
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    j_lam: wp.array2d(dtype=wp.spatial_vector),
    j_kind: wp.array2d(dtype=wp.vec2),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    j_fix: wp.array2d(dtype=wp.spatial_vector),
    j_c: wp.array2d(dtype=wp.spatial_vector),
    j_ang: wp.array2d(dtype=wp.vec2),
    s: int,
    j: int,
    n_joints: int,
    first: bool,
):
    """``prefetch`` what the active-set check of joint j reads: its rows, D_j, B_{j+1} and the
    multipliers of j + 1 (B_j and those of j - 1 and j with ``first``)."""
    nxt = wp.min(j + 1, n_joints - 1)
    prefetch(j_d, s, j)
    prefetch(j_kind, s, j)
    prefetch(j_mask, s, j)
    prefetch(j_fix, s, j)
    prefetch(j_c, s, j)
    prefetch(j_ang, s, j)
    prefetch(j_b, s, nxt)
    prefetch(j_lam, s, nxt)
    if first:
        prefetch(j_b, s, j)
        prefetch(j_lam, s, j)
        prefetch(j_lam, s, wp.max(j - 1, 0))


@wp.func
def mul_servo(m: wp.spatial_matrix, f: wp.spatial_vector, transpose: int) -> wp.spatial_vector:
    """m @ f (m^T @ f if ``transpose``) for f zero outside rows 4 and 5, the servo rows: fixed
    impulses of saturated servos are the only nonzero entries of ``j_fix``."""
    out = wp.spatial_vector()
    for r in range(6):
        if transpose != 0:
            out[r] = m[4, r] * f[4] + m[5, r] * f[5]
        else:
            out[r] = m[r, 4] * f[4] + m[r, 5] * f[5]
    return out


@wp.func
def servo_rows(m: wp.spatial_matrix, x: wp.spatial_vector, transpose: int) -> wp.vec2:
    """Rows 4 and 5 (the servo rows) of m @ x (of m^T @ x if ``transpose``)."""
    out = wp.vec2()
    for k in range(2):
        v = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
        for c in range(6):
            if transpose != 0:
                v = v + m[c, 4 + k] * x[c]
            else:
                v = v + m[4 + k, c] * x[c]
        out[k] = v
    return out


@wp.func
def held_inverse_mass(
    b_n: wp.array2d(dtype=wp.vec3),
    b_f: wp.array2d(dtype=float),
    b_ll: wp.array2d(dtype=Any),
    b_la: wp.array2d(dtype=Any),
    b_aa: wp.array2d(dtype=Any),
    s: int,
    i: int,
    radius: float,
    inv_m: float,
    inv_i: float,
    w_tan: float,
):
    """Inverse mass of body i in the joint solve, W = [[ll, la], [la^T, aa]] (linear, angular):
    W - W A^T (A W A^T)^-1 A W with A the blocked rows, from the body's held slot (normal
    b_n[2i], flags b_f[2i] held and b_f[2i+1] sticking). A held contact (normal n, pointing at
    the body) blocks the centre along n; a sticking one also blocks both tangential directions of
    the contact point r = -radius n, rows [t, r x t] (the sphere may still roll about that point
    and spin about n). The three rows are W-orthogonal, so the blocks have the closed form below."""
    n = b_n[s, 2 * i]
    held = b_f[s, 2 * i]
    stick = b_f[s, 2 * i + 1]
    eye = wp.identity(n=3, dtype=float)
    pt = eye - wp.outer(n, n) * held
    ll = pt * inv_m
    la = wp.mat33(0.0)
    aa = eye * inv_i
    if held * stick > 0.0:
        ll = pt * (inv_m - inv_m * inv_m / w_tan)
        la = wp.skew(n * (-radius)) * (inv_m * inv_i / w_tan)
        aa = eye * inv_i - pt * (inv_i * inv_i * radius * radius / w_tan)
    store33(b_ll, s, i, ll)
    store33(b_la, s, i, la)
    store33(b_aa, s, i, aa)


@wp.func
def claim_slot(
    b_n: wp.array2d(dtype=wp.vec3),
    b_f: wp.array2d(dtype=float),
    b_pen: wp.array2d(dtype=float),
    b_ci: wp.array2d(dtype=int),
    s: int,
    slot: int,
    n: wp.vec3,
    pen: float,
    ci: int,
):
    """Keep the deepest contact of a body's slot."""
    if pen > b_pen[s, slot]:
        b_n[s, slot] = n
        b_f[s, slot] = 1.0
        b_pen[s, slot] = pen
        b_ci[s, slot] = ci


@wp.func
def record_contact(
    c_a: wp.array2d(dtype=int),
    c_b: wp.array2d(dtype=int),
    c_n: wp.array2d(dtype=wp.vec3),
    c_lam: wp.array2d(dtype=float),
    c_pen: wp.array2d(dtype=float),
    c_vn: wp.array2d(dtype=float),
    s: int,
    ci: int,
    a: int,
    b: int,
    n: wp.vec3,
    lam: float,
    pen: float,
    vn: float,
):
    c_a[s, ci] = a
    c_b[s, ci] = b
    c_n[s, ci] = n
    c_lam[s, ci] = lam
    c_pen[s, ci] = pen
    c_vn[s, ci] = vn


@wp.func
def static_contact(
    xs: wp.array2d(dtype=wp.vec3),
    vs: wp.array2d(dtype=wp.vec3),
    ws: wp.array2d(dtype=wp.vec3),
    b_n: wp.array2d(dtype=wp.vec3),
    b_f: wp.array2d(dtype=float),
    b_pen: wp.array2d(dtype=float),
    b_ci: wp.array2d(dtype=int),
    c_a: wp.array2d(dtype=int),
    c_b: wp.array2d(dtype=int),
    c_n: wp.array2d(dtype=wp.vec3),
    c_lam: wp.array2d(dtype=float),
    c_pen: wp.array2d(dtype=float),
    c_vn: wp.array2d(dtype=float),
    s: int,
    i: int,
    ci: int,
    n: wp.vec3,
    pen: float,
    radius: float,
    mass: float,
):
    """Contact ``ci`` of body i with static geometry (ground or a box; normal n out of it, depth
    pen in m): recorded, offered to the body's held slot, and the body pushed out along n."""
    claim_slot(b_n, b_f, b_pen, b_ci, s, 2 * i, n, pen, ci)
    r = n * (-radius)
    vn = wp.dot(vs[s, i] + wp.cross(ws[s, i], r), n)
    record_contact(c_a, c_b, c_n, c_lam, c_pen, c_vn, s, ci, i, -1, n, pen * mass, pen, vn)
    xs[s, i] = xs[s, i] + n * pen


@wp.func
def push_out_static(
    xs: wp.array2d(dtype=wp.vec3),
    vs: wp.array2d(dtype=wp.vec3),
    ws: wp.array2d(dtype=wp.vec3),
    b_n: wp.array2d(dtype=wp.vec3),
    b_f: wp.array2d(dtype=float),
    b_pen: wp.array2d(dtype=float),
    b_ci: wp.array2d(dtype=int),
    c_a: wp.array2d(dtype=int),
    c_b: wp.array2d(dtype=int),
    c_n: wp.array2d(dtype=wp.vec3),
    c_lam: wp.array2d(dtype=float),
    c_pen: wp.array2d(dtype=float),
    c_vn: wp.array2d(dtype=float),
    box_lo: wp.array(dtype=wp.vec3),
    box_hi: wp.array(dtype=wp.vec3),
    n_boxes: int,
    s: int,
    n_seg: int,
    nc: int,
    cap: int,
    floor: float,
    allow: float,
    radius: float,
    mass: float,
) -> int:
    """Every sphere of snake ``s`` whose centre is below ``floor`` (m), or deeper than ``allow``
    (m) in a box near the chain's bounds, pushed out by the excess and recorded as static
    contacts ``nc``, ``nc + 1``, ... (at most ``cap``); returns the new count. The contact pass:
    floor = radius, allow = 0; the catch: CATCH_DEPTH radii deep."""
    lo, hi = chain_bounds(xs, s, n_seg, radius)
    ez = wp.vec3(0.0, 0.0, 1.0)
    i = int(0)  # noqa: UP018, RUF046
    while i < n_seg:
        pen = floor - xs[s, i][2]
        if pen > 0.0 and nc < cap:
            static_contact(xs, vs, ws, b_n, b_f, b_pen, b_ci, c_a, c_b, c_n, c_lam, c_pen, c_vn,
                           s, i, nc, ez, pen, radius, mass)
            nc += 1
        i += 1
    for k in range(n_boxes):
        blo = box_lo[k]
        bhi = box_hi[k]
        if boxes_apart(blo, bhi, lo, hi):
            continue
        for i in range(n_seg):
            bc = box_contact(xs[s, i], radius, blo, bhi)
            pen = bc[3] - allow
            if pen > 0.0 and nc < cap:
                static_contact(xs, vs, ws, b_n, b_f, b_pen, b_ci, c_a, c_b, c_n, c_lam, c_pen,
                               c_vn, s, i, nc, wp.vec3(bc[0], bc[1], bc[2]), pen, radius, mass)
                nc += 1
    return nc


@wp.func
def start_point(xp: wp.vec3, qp: wp.quat, q: wp.quat, r: wp.vec3) -> wp.vec3:
    """Where the body point now at offset r (m, world) from its centre was at the substep's
    start pose (xp, qp)."""
    return xp + wp.quat_rotate(qp, wp.quat_rotate_inv(q, r))


#: how far past its limit (rad) a joint may be turned by the static friction that holds a self
#: contact (``push_apart_self``); a correction that would go further is halved, up to 3 times,
#: then dropped. Unguarded, an excess adversary drove joints 268 mrad past (bound 100).
HOLD_EXCESS = wp.constant(0.02)


@wp.func
def push_apart_self(
    xs: wp.array2d(dtype=wp.vec3),
    qs: wp.array2d(dtype=wp.quat),
    xps: wp.array2d(dtype=wp.vec3),
    qps: wp.array2d(dtype=wp.quat),
    vs: wp.array2d(dtype=wp.vec3),
    ws: wp.array2d(dtype=wp.vec3),
    c_a: wp.array2d(dtype=int),
    c_b: wp.array2d(dtype=int),
    c_n: wp.array2d(dtype=wp.vec3),
    c_lam: wp.array2d(dtype=float),
    c_pen: wp.array2d(dtype=float),
    c_vn: wp.array2d(dtype=float),
    s: int,
    n_seg: int,
    nc: int,
    cap: int,
    radius: float,
    mass: float,
    inv_i: float,
    w_tan: float,
    mu_hold: float,
    limit: float,
) -> int:
    """Every overlapping pair of non-adjacent segments (|i - k| >= 3) of snake ``s`` pushed
    apart, equal and opposite (momentum kept), in order (Gauss-Seidel), and recorded as
    contacts ``nc``, ``nc + 1``, ... (at most ``cap``); returns the new count.
    ``mu_hold`` > 0 (``SnakeConfig.self_static_friction``): static friction at the position
    level, as XPBD's: the contact points' relative slip over the substep (from the bodies'
    poses ``xps``, ``qps`` at its start) is undone, both spheres moved and turned by their free
    inverse masses, where the tangential correction stays within ``mu_hold`` times the normal
    one (``inv_i``: a sphere's inverse inertia, ``w_tan``: its inverse mass at a surface point
    along a tangent); beyond, the velocity pass's dynamic friction acts alone. The turn must
    leave the four joints of the two spheres within ``HOLD_EXCESS`` of ``limit`` (rad); else it
    is halved, at most 3 times, then dropped."""
    two_r = 2.0 * radius
    i = int(0)  # noqa: UP018, RUF046
    while i < n_seg:
        k = i + 3
        while k < n_seg:
            xa = xs[s, i]
            xb = xs[s, k]
            dlt = xa - xb
            d2 = wp.dot(dlt, dlt)
            if d2 < two_r * two_r and d2 > 1.0e-12 and nc < cap:
                d = wp.sqrt(d2)
                n = dlt / d
                pen = two_r - d
                ra = n * (-radius)
                rb = n * radius
                vrel = (vs[s, i] + wp.cross(ws[s, i], ra)) - (vs[s, k] + wp.cross(ws[s, k], rb))
                record_contact(c_a, c_b, c_n, c_lam, c_pen, c_vn, s, nc, i, k, n,
                               pen * 0.5 * mass, pen, wp.dot(vrel, n))
                nc += 1
                xa = xa + n * (0.5 * pen)
                xb = xb - n * (0.5 * pen)
                if mu_hold > 0.0:
                    qa = qs[s, i]
                    qb = qs[s, k]
                    slip = ((xa + ra) - start_point(xps[s, i], qps[s, i], qa, ra)) - (
                        (xb + rb) - start_point(xps[s, k], qps[s, k], qb, rb))
                    slip_t = slip - n * wp.dot(slip, n)
                    sl = wp.length(slip_t)
                    w_t = 2.0 * w_tan  # both free spheres
                    if sl > 1.0e-12 and sl < mu_hold * (pen * 0.5 * mass) * w_t:
                        p = slip_t * (-1.0 / w_t)
                        tan_hold = wp.tan(limit + HOLD_EXCESS)
                        for halving in range(4):
                            qa2 = rotate_by(qa, wp.cross(ra, p) * inv_i)
                            qb2 = rotate_by(qb, wp.cross(rb, -p) * inv_i)
                            past = past_limit(qa2, qs[s, i + 1], tan_hold) + past_limit(
                                qs[s, k - 1], qb2, tan_hold)
                            if i > 0:
                                past += past_limit(qs[s, i - 1], qa2, tan_hold)
                            if k < n_seg - 1:
                                past += past_limit(qb2, qs[s, k + 1], tan_hold)
                            if past == 0:
                                xa = xa + p / mass
                                xb = xb - p / mass
                                qs[s, i] = qa2
                                qs[s, k] = qb2
                                break
                            p = p * 0.5
                xs[s, i] = xa
                xs[s, k] = xb
            k += 1
        i += 1
    return nc


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return __fmul_rn(a, b);
#else
return a * b;
#endif
""")
def mask_mul(a: float, b: float) -> float:
    """a * b rounded as a product on its own, never fused into a multiply-add: on the GPU a
    masked block gets the same bits whether it is stored and loaded or used where it is made
    (NVRTC may fuse a product that goes to a store into nothing, one that goes on into either
    side of the next subtraction), so every launch shape gives the same results
    (``simulate_kernel``'s ``store_masked``)."""
    ...


@wp.func
def mask_rows_cols(d: wp.spatial_matrix, mr: wp.spatial_vector,
                   mc: wp.spatial_vector) -> wp.spatial_matrix:
    """``d`` with row r times ``mr[r]`` and column c times ``mc[c]`` (masks of 0 or 1). Only
    the servo rows (4, 5) are ever masked (the attachment and twist rows are always kept), and
    a product with a mask of 1 is the factor itself, so only the servo rows' and columns'
    products are made: the same bits as all 72."""
    out = wp.spatial_matrix()
    for r in range(6):
        for c in range(6):
            v = d[r, c]
            if r >= 4:
                v = mask_mul(v, mr[r])
            if c >= 4:
                v = mask_mul(v, mc[c])
            out[r, c] = v
    return out


@wp.func
def mask_sym(d: wp.spatial_matrix, m: wp.spatial_vector) -> wp.spatial_matrix:
    """Keep rows/columns with m = 1, make the others identity rows. Kept rows get a compliance
    of COMPLIANCE times their diagonal, so that a chain held by many contacts (more rows than
    free coordinates) still has a unique, bounded solution."""
    out = mask_rows_cols(d, m, m)
    for r in range(6):
        out[r, r] = out[r, r] * (1.0 + COMPLIANCE) + (1.0 - m[r])
    return out


@wp.func
def masked_diagonal(
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
) -> wp.spatial_matrix:
    """D_j (joint j) as ``mask_sym`` makes it for the recursion."""
    return mask_sym(j_d[s, j], j_mask[s, j])


@wp.func
def masked_coupling(
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
) -> wp.spatial_matrix:
    """B_j (joint j-1 with j) with the active rows of both joints only."""
    return mask_rows_cols(j_b[s, j], j_mask[s, j - 1], j_mask[s, j])


@wp.func
def tracked_diagonal(
    j_d: wp.array2d(dtype=wp.spatial_matrix),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
) -> wp.spatial_matrix:
    """``masked_diagonal`` without the masks' products where both servo rows are active (a
    product by a mask of 1 is its factor: the same bits)."""
    m = j_mask[s, j]
    if m[4] + m[5] == 2.0:
        out = j_d[s, j]
        for r in range(6):
            out[r, r] = out[r, r] * (1.0 + COMPLIANCE) + (1.0 - m[r])
        return out
    return mask_sym(j_d[s, j], m)


@wp.func
def tracked_coupling(
    j_b: wp.array2d(dtype=wp.spatial_matrix),
    j_mask: wp.array2d(dtype=wp.spatial_vector),
    s: int,
    j: int,
) -> wp.spatial_matrix:
    """``masked_coupling``, B_j itself where both joints' servo rows are active."""
    ma = j_mask[s, j - 1]
    mb = j_mask[s, j]
    if ma[4] + ma[5] + mb[4] + mb[5] == 4.0:
        return j_b[s, j]
    return mask_rows_cols(j_b[s, j], ma, mb)


@wp.func
def rotate_by(q: wp.quat, dtheta: wp.vec3) -> wp.quat:
    """First-order XPBD orientation update by a small world-frame rotation vector (rad)."""
    dq = wp.quat(dtheta[0], dtheta[1], dtheta[2], 0.0) * q
    return wp.normalize(
        wp.quat(q[0] + 0.5 * dq[0], q[1] + 0.5 * dq[1], q[2] + 0.5 * dq[2], q[3] + 0.5 * dq[3])
    )


@wp.func
def joint_angles(qa: wp.quat, qb: wp.quat) -> wp.vec2:
    """(horizontal, vertical) Cardan angles of the relative rotation R_a^T R_b = Rz(h) Ry(v)."""
    d = chain_axis_in(qa, qb)
    return wp.vec2(wp.atan2(d[1], d[0]), wp.atan2(-d[2], wp.sqrt(d[0] * d[0] + d[1] * d[1])))


@wp.func
def past_limit(qa: wp.quat, qb: wp.quat, tan_lim: float) -> int:
    """1 if either Cardan angle of ``joint_angles`` is past the angle whose tangent is
    ``tan_lim`` (< pi/2), else 0: the same test without the arctangents."""
    d = chain_axis_in(qa, qb)
    flat2 = d[0] * d[0] + d[1] * d[1]
    if d[0] <= 0.0 or wp.abs(d[1]) > tan_lim * d[0] or d[2] * d[2] > tan_lim * tan_lim * flat2:
        return 1
    return 0


@wp.func
def joint_stops(
    qs: wp.array2d(dtype=wp.quat),
    ws: wp.array2d(dtype=wp.vec3),
    s: int,
    n_seg: int,
    limit: float,
    h: float,
):
    """Hard joint stops at the velocity level (speculative, as speculative contacts): a joint
    whose angular velocity (rad/s) would carry an actuated angle past its limit (rad) within
    the next substep of h (s) has that approach rate cut to what reaches the limit, by equal
    and opposite angular impulses on its two spheres (momentum kept, energy only removed); the
    rate at or past the limit becomes 0. Without it, a solve that swung a joint far in one
    substep (two held, sticking spheres closing a gap) left a spin that carried the next
    prediction up to 0.8 rad past the limit, more than one linearised limit row pulls back.
    Head to tail, once (Gauss-Seidel); a joint whose angles the rate cannot reach the limit
    from is skipped (|gradient| <= 11, ``cardan_rows``; tested as ``past_limit``, without
    arctangents)."""
    j = int(0)  # noqa: UP018, RUF046
    while j < n_seg - 1:
        qa = qs[s, j]
        qb = qs[s, j + 1]
        wrel = ws[s, j + 1] - ws[s, j]
        reach = 11.0 * wp.length(wrel) * h
        near = 1
        if reach < limit:
            near = past_limit(qa, qb, wp.tan(limit - reach))
        if near == 1:
            ang3 = cardan_angles(qa, qb)
            g = cardan_rows(qa, ang3)
            for k in range(2):
                gk = wp.vec3(g[k, 0], g[k, 1], g[k, 2])
                rate = wp.dot(gk, ws[s, j + 1] - ws[s, j])
                room_hi = wp.max(limit - ang3[k], 0.0) / h
                room_lo = wp.min(-limit - ang3[k], 0.0) / h
                target = wp.clamp(rate, room_lo, room_hi)
                if target != rate:
                    dw = gk * ((rate - target) / (2.0 * wp.dot(gk, gk)))
                    ws[s, j] = ws[s, j] + dw
                    ws[s, j + 1] = ws[s, j + 1] - dw
        j += 1


@wp.func
def clamp_angle(a: float, lim: float) -> float:
    """Desired angle made safe: non-finite -> 0, then clamped to +-lim."""
    if not wp.isfinite(a):
        return 0.0
    return wp.clamp(a, -lim, lim)


@wp.func
def servo_target(ang0: float, desired: float, gain: float, h: float, limit: float) -> float:
    """The ODE-style servo's angle at the end of a substep of h (rad): from ``ang0`` (at its
    start) at the joint speed gain * (desired - ang0), the desired angle and the result
    clamped to +-limit."""
    return wp.clamp(ang0 + gain * (clamp_angle(desired, limit) - ang0) * h, -limit, limit)


@wp.func
def box_contact(c: wp.vec3, r: float, lo: wp.vec3, hi: wp.vec3) -> wp.vec4:
    """Sphere (centre c, radius r) against an AABB: (normal out of the box, penetration);
    penetration <= 0 means no contact."""
    cp = wp.vec3(
        wp.clamp(c[0], lo[0], hi[0]), wp.clamp(c[1], lo[1], hi[1]), wp.clamp(c[2], lo[2], hi[2])
    )
    d = c - cp
    d2 = wp.dot(d, d)
    if d2 > r * r:
        return wp.vec4(0.0, 0.0, 1.0, -1.0)
    if d2 > 1.0e-12:
        dist = wp.sqrt(d2)
        n = d / dist
        return wp.vec4(n[0], n[1], n[2], r - dist)
    # centre inside the box: push out through the nearest face
    best = c[0] - lo[0]
    n = wp.vec3(-1.0, 0.0, 0.0)
    if hi[0] - c[0] < best:
        best = hi[0] - c[0]
        n = wp.vec3(1.0, 0.0, 0.0)
    if c[1] - lo[1] < best:
        best = c[1] - lo[1]
        n = wp.vec3(0.0, -1.0, 0.0)
    if hi[1] - c[1] < best:
        best = hi[1] - c[1]
        n = wp.vec3(0.0, 1.0, 0.0)
    if c[2] - lo[2] < best:
        best = c[2] - lo[2]
        n = wp.vec3(0.0, 0.0, -1.0)
    if hi[2] - c[2] < best:
        best = hi[2] - c[2]
        n = wp.vec3(0.0, 0.0, 1.0)
    return wp.vec4(n[0], n[1], n[2], r + best)


@wp.func
def chain_bounds(xs: wp.array2d(dtype=wp.vec3), s: int, n_seg: int, radius: float):
    """(lo, hi): the corners of an axis-aligned box around snake ``s``'s spheres (m)."""
    lo = wp.vec3(1.0e30)
    hi = wp.vec3(-1.0e30)
    i = int(0)  # noqa: UP018, RUF046
    while i < n_seg:
        lo = wp.min(lo, xs[s, i])
        hi = wp.max(hi, xs[s, i])
        i += 1
    return lo - wp.vec3(radius), hi + wp.vec3(radius)


@wp.func
def boxes_apart(blo: wp.vec3, bhi: wp.vec3, lo: wp.vec3, hi: wp.vec3) -> bool:
    """Whether the axis-aligned boxes (blo, bhi) and (lo, hi) are disjoint."""
    return (blo[0] > hi[0] or blo[1] > hi[1] or blo[2] > hi[2]
            or bhi[0] < lo[0] or bhi[1] < lo[1] or bhi[2] < lo[2])


@wp.func
def state_worst(
    xs: wp.array2d(dtype=wp.vec3),
    vs: wp.array2d(dtype=wp.vec3),
    qs: wp.array2d(dtype=wp.quat),
    s: int,
    n_seg: int,
    radius: float,
    limit: float,
    box_lo: wp.array(dtype=wp.vec3),
    box_hi: wp.array(dtype=wp.vec3),
    n_boxes: int,
    worst: wp.vec3,
) -> wp.vec3:
    """``worst`` (deepest overlap m, largest joint angle past its limit rad, fastest sphere
    m/s) raised to snake ``s``'s present state; overlaps with the ground, the boxes and the
    segments not adjacent."""
    pen = worst[0]
    excess = worst[1]
    speed = worst[2]
    for i in range(n_seg):
        x = xs[s, i]
        speed = wp.max(speed, wp.length(vs[s, i]))
        pen = wp.max(pen, radius - x[2])
        for k in range(i + 3, n_seg):
            pen = wp.max(pen, 2.0 * radius - wp.length(x - xs[s, k]))
    lo, hi = chain_bounds(xs, s, n_seg, radius)
    for k in range(n_boxes):  # a box apart from the chain's bounds touches no sphere
        blo = box_lo[k]
        bhi = box_hi[k]
        if boxes_apart(blo, bhi, lo, hi):
            continue
        for i in range(n_seg):
            pen = wp.max(pen, box_contact(xs[s, i], radius, blo, bhi)[3])
    for j in range(n_seg - 1):
        ang = joint_angles(qs[s, j], qs[s, j + 1])
        excess = wp.max(excess, wp.abs(ang[0]) - limit)
        excess = wp.max(excess, wp.abs(ang[1]) - limit)
    return wp.vec3(pen, excess, speed)


@wp.func
def end_steps(lane: int, lanes: int, split: int, total: int) -> wp.vec2i:
    """Steps [first, end) of a two-ended recursion of ``total`` steps that ``lane`` takes: all of
    them with one thread per snake; else lane 0 the first ``split`` (the head side), lane 1 the
    rest (the tail side), the other lanes none."""
    if lanes == 1:
        return wp.vec2i(0, total)
    if lane == 0:
        return wp.vec2i(0, split)
    if lane == 1:
        return wp.vec2i(split, total)
    return wp.vec2i(0, 0)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
unsigned int base = (threadIdx.x & 31u) & ~(unsigned int)(lanes - 1);
__syncwarp(lanes >= 32 ? 0xffffffffu : (((1u << lanes) - 1u) << base));
#else
WP_TILE_SYNC();
#endif
""")
def snake_sync(lanes: int):
    """Barrier of the ``lanes`` threads (a power of two, at most a warp) that share a snake,
    with their memory writes visible to each other after it. On a GPU they are aligned lanes of
    one warp (``__syncwarp`` with their mask), so the snakes of a block or warp wait for nobody
    else and may take different paths; on the CPU a block is one snake (Warp's cooperative CPU
    blocks switch fibres here)."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
return clock64();
#else
return (long long)__builtin_readcyclecounter();
#endif
""")
def cycles() -> wp.int64:
    """The clock: the SM's cycle counter on a GPU, the core's time-stamp counter on the CPU."""
    ...


@wp.func
def tick(prof: wp.array2d(dtype=wp.int64), s: int, lane: int, phase: int, since: wp.int64):
    """Add the cycles from ``since`` to now to ``prof[s, phase]`` (lane 0 only); now."""
    now = cycles()
    if lane == 0:
        prof[s, phase] = prof[s, phase] + (now - since)
    return now


@functools.cache
def simulate_kernel(lanes: int, profile: bool = False, fast_math: bool = False,
                    audit: bool = False, max_registers: int = 0,
                    shared_spills: int = 0, store_masked: bool = False,
                    padded: bool = False, carry_gram: bool = True,
                    keep_push: bool = True, skip_unread: bool = True,
                    skip_ones: bool = True, lean_index: bool = True,
                    prefetch: int = 0) -> wp.Kernel:
    """The physics kernel with ``lanes`` threads per snake (cached: one compile each).

    ``lanes == 1`` (the CPU, and GPU launches of many snakes): a thread simulates a snake from
    start to end. ``lanes > 1`` (a power of two up to 32, for GPU launches that would leave
    most of the GPU idle): ``lanes`` neighbouring threads of a warp share one snake. The loops
    over segments or joints whose iterations are independent are spread over the lanes (lane
    ``l`` takes ``l, l + lanes, ...``), the two ends of the block factorisation's recursion run
    on lanes 0 and 1, the Gauss-Seidel parts (contact lists, self contacts, the velocity pass)
    on lane 0, and a barrier of the snake's lanes (``snake_sync``) separates the phases. Every
    value is computed by the same operations in the same order whatever ``lanes`` is, so the
    results are bit-identical (tests check this on the CPU, whose fibres run a block's lanes
    one after another between barriers). Launch it on ``dim=[pop, lanes]`` with a block size
    that is a multiple of ``lanes`` (on the CPU: ``lanes``, one snake per block).
    ``profile``: a variant for bench/phases.py that adds lane 0's clock cycles in each of
    ``PHASES`` (barrier waits included) to ``prof[snake, phase]``, and counts the joint solve's
    sweeps and the rows they refactor in ``prof[snake, N_PHASES]`` and ``[N_PHASES + 1]``, and
    each substep's sweeps in ``prof[snake, N_PHASES + 2 + step * substeps + sub]``.
    ``fast_math``: a module of its own compiled with Warp's ``fast_math`` option (NVRTC's
    approximate division, square root and transcendentals, denormals flushed; CPU builds are
    precise either way), for ``SnakeConfig.fast_math``.
    ``audit``: a variant that raises ``max_pen``, ``max_excess`` and ``max_speed`` to the state
    at the end of every substep, not only at the control-step samples (``simulate(...,
    audit=True)``; lane 0 alone, after the velocity pass's barrier).
    ``max_registers``, ``shared_spills`` (CUDA builds only; the arithmetic and so the results
    are the same, bench/cuda_options.py times them): at most that many registers a thread
    (``__maxnreg__``: more warps fit an SM, more spills); spills to shared memory instead of
    local memory, sized for blocks of at most ``shared_spills`` threads rounded up to a whole
    warp (``__launch_bounds__``: launch it with no more). The rounding is needed: under a bound
    of 8 or 16 threads ptxas (NVRTC 13, as Warp 1.20.1 bundles it) sizes the spill area for
    that many threads but lays its slots out a warp wide (128 bytes a slot), so spills run past
    the block's shared memory: CUDA error 700 on an H100 and an H200, compute-sanitizer's
    "Invalid __shared__ write" at the first spill (physics README, "Spills in shared memory").
    ``store_masked`` (what the lanes run): the terms phase stores each joint's masked blocks
    (D_j, B_j with the active rows only; ``j_dm``, ``j_bm`` [pop, joints]) for the recursion;
    off, the recursion computes them from D_j, B_j and the masks where it uses them (the same
    bits, ``mask_mul``; those arrays get 0 columns): 4.0 kB less scratch and stores a
    snake-substep, more serial arithmetic. Off, one thread a snake runs 1.07-1.08x faster at
    20,000 snakes on an H200 with the same bits (``bench/same_bits.py``), the lanes 0.97-1.00x
    at 200 and 2,000, so ``simulate`` turns it on for CUDA launches of several threads a snake
    only (``_simulate._MASKED``; physics README, "Masked blocks computed where they are used").
    ``skip_ones`` (what the CPU runs; with ``store_masked`` off): where a joint's servo rows
    are both active (masks of 1), the recursion takes D_j and B_j without the masks' products
    (``tracked_diagonal``, ``tracked_coupling``; the same bits): with it the CPU makes 3.7 %
    fewer instructions than storing the masked blocks, where computing them every time made
    3 % more; GPUs build without it (a branch on each snake's masks would split a warp).
    ``padded`` (what ``simulate`` runs on a GPU): the 3x3 blocks (``b_ll``, ``b_la``, ``b_aa``,
    ``j_g``) stored as ``MAT34``, so that a GPU reads each as three 16-byte words
    (``load33``): the same bits, 1.04-1.05x at 200 snakes on an H100, 1.01x at 2,000,
    0.99-1.00x at 20,000; on the CPU it makes 1.4 % more instructions, so the CPU keeps
    ``wp.mat33`` (physics README, "Wide loads").
    ``carry_gram`` (what the CPU runs): one thread a snake takes each joint's J W product for
    the next joint's coupling block from ``chain_gram`` instead of computing it again (the same
    bits, 2.0 % fewer CPU instructions); GPUs build without it, where the carried products
    cost spills (ptxas: 1,108 -> 1,524 bytes of spill stores at 8 lanes, 1,012 -> 1,324 at one
    thread a snake).
    ``keep_push`` (what the CPU runs): the step's check of how far it turns each sphere keeps
    the sphere's impulse and turn (``b_imp``, ``b_turn`` [pop, n_seg]; 0 columns without) for
    the update that follows, instead of computing them again (the same bits, 1.4 % fewer CPU
    instructions); GPUs build without it, where it adds spills (ptxas: 1,012 -> 1,060 bytes of
    spill stores at one thread a snake, 1,108 -> 1,144 at 8 lanes).
    ``skip_unread`` (what the CPU runs): the Gram loop leaves out the entries of the inner
    joints' D_j that their solve never reads (``read_rows``; the same bits, 3.7 % fewer CPU
    instructions); GPUs build without it (a branch on the joint, which would split the lanes
    of a snake).
    ``lean_index`` (what every launch runs whose two-index arrays have all their elements
    within 4 GiB of their starts, ``_simulate.lean_index``): the two-index arrays'
    addresses by ``INDEXING`` instead of Warp's indexing: the same bits on the CPU and on an
    H200 and an H100 at one thread a snake and at 2, 4, 8 and 16 lanes; 0.93x the CPU's
    instructions; on a GPU 0.80x the machine code and a tenth to a third of the spill stores,
    on an H200 1.45x at 2,000 snakes (8 lanes) and 1.32x at 20,000 (one thread a snake)
    (physics README, "Leaner addresses", "32-bit offsets on GPUs"). (64-bit offsets on a GPU,
    tried first, made one thread a snake round differently from the lanes.)
    ``prefetch`` (CUDA builds; 0: none): the solve's loops over joints and spheres ask the L1
    cache for what their iteration that many iterations ahead will read (``prefetch``), so
    that its loads do not wait for the GPU's memory one after another; hints only, the same
    values and bits.
    """
    coop = lanes > 1
    m33 = MAT34 if padded else wp.mat33
    masked_d = tracked_diagonal if skip_ones else masked_diagonal  # the recursion's, unstored
    masked_b = tracked_coupling if skip_ones else masked_coupling
    suffix = ("_profile" if profile else "") + ("_fast" if fast_math else "") + (
        "_audit" if audit else "") + (f"_reg{max_registers}" if max_registers else "") + (
        f"_smem{shared_spills}" if shared_spills else "") + (
        "_stored" if store_masked else "") + ("_padded" if padded else "") + (
        "" if carry_gram else "_nocarry") + ("" if keep_push else "_nokeep") + (
        "" if skip_unread else "_whole") + ("" if skip_ones else "_masks") + (
        "" if lean_index else "_strided") + (f"_prefetch{prefetch}" if prefetch else "")
    build = {}
    if max_registers:
        build["cuda_max_registers"] = max_registers
    if shared_spills:
        build.update(enable_cuda_smem_spilling=True, launch_bounds=-(-shared_spills // 32) * 32)

    def simulate_snakes(
        angles: wp.array4d(dtype=float),  # [pop, steps, joints, 2] desired angles (rad)
        dead: wp.array(dtype=int),  # [joints] 1 = actuators dead (limp)
        box_lo: wp.array(dtype=wp.vec3),  # [n_boxes] min corners (m)
        box_hi: wp.array(dtype=wp.vec3),  # [n_boxes] max corners (m)
        n_boxes: int,
        n_seg: int,
        n_steps: int,
        substeps: int,
        sweeps: int,  # most active-set sweeps of the joint solve per substep
        radius: float,
        mass: float,
        limit: float,
        tau_max: float,
        gain: float,
        mu_s: float,
        mu_d: float,
        mu_s_self: float,  # static and dynamic coefficients between two segments
        mu_d_self: float,
        mu_hold: float,  # mu_s_self where self_static_friction holds self contacts, else 0
        restitution: float,
        mu_roll: float,  # rolling resistance length (m); 0: spheres roll freely
        gravity: float,
        dt_control: float,
        drop_height: float,
        record_segments: int,
        offset: int,
        # scratch state [pop, n_seg]
        xs: wp.array2d(dtype=wp.vec3),
        qs: wp.array2d(dtype=wp.quat),
        vs: wp.array2d(dtype=wp.vec3),
        ws: wp.array2d(dtype=wp.vec3),
        xps: wp.array2d(dtype=wp.vec3),
        qps: wp.array2d(dtype=wp.quat),
        # held contacts [pop, 2 * n_seg]: slot 2i the deepest static contact (ground, boxes) of
        # body i, b_f[2i] = 1 while it holds the body, b_f[2i+1] = 1 while it also sticks
        b_n: wp.array2d(dtype=wp.vec3),  # normal, pointing at body i
        b_f: wp.array2d(dtype=float),  # held / sticking flags
        b_pen: wp.array2d(dtype=float),  # its depth
        b_ci: wp.array2d(dtype=int),  # its index in the contact list
        b_ll: wp.array2d(dtype=m33),  # [pop, n_seg] inverse mass in the joint solve: linear,
        b_la: wp.array2d(dtype=m33),  # linear-angular coupling,
        b_aa: wp.array2d(dtype=m33),  # angular (``held_inverse_mass``)
        b_rel: wp.array2d(dtype=int),  # [pop, n_seg] 1 = its contact let go in this sweep
        # [pop, n_seg] each sphere's impulse in the step and the turn it gives ([pop, 0]
        # without ``keep_push``)
        b_imp: wp.array2d(dtype=wp.spatial_vector),
        b_turn: wp.array2d(dtype=wp.vec3),
        # scratch of the chain solve [pop, joints]
        j_ra: wp.array2d(dtype=wp.vec3),  # attachment offsets of the joint's two bodies
        j_rb: wp.array2d(dtype=wp.vec3),
        j_g: wp.array2d(dtype=m33),  # gradients of (twist, horizontal, vertical)
        j_d: wp.array2d(dtype=wp.spatial_matrix),
        j_b: wp.array2d(dtype=wp.spatial_matrix),
        j_l: wp.array2d(dtype=wp.spatial_matrix),  # Cholesky factors of the eliminated blocks
        j_x: wp.array2d(dtype=wp.spatial_matrix),  # L_{j-1}^-1 B_j
        # D_j and B_j with the active rows only ([pop, 0] where not ``store_masked``)
        j_dm: wp.array2d(dtype=wp.spatial_matrix),
        j_bm: wp.array2d(dtype=wp.spatial_matrix),
        j_rhs: wp.array2d(dtype=wp.spatial_vector),  # right-hand side before the elimination
        j_c: wp.array2d(dtype=wp.spatial_vector),
        j_y: wp.array2d(dtype=wp.spatial_vector),
        j_lam: wp.array2d(dtype=wp.spatial_vector),
        j_mask: wp.array2d(dtype=wp.spatial_vector),
        j_fix: wp.array2d(dtype=wp.spatial_vector),
        j_ang: wp.array2d(dtype=wp.vec2),
        j_kind: wp.array2d(dtype=wp.vec2),
        j_sat: wp.array2d(dtype=wp.vec2),  # sign of a motor saturated in the last substep, or 0
        # scratch contacts [pop, n_seg * CONTACTS_PER_SEGMENT]
        c_a: wp.array2d(dtype=int),
        c_b: wp.array2d(dtype=int),
        c_n: wp.array2d(dtype=wp.vec3),
        c_lam: wp.array2d(dtype=float),
        c_vn: wp.array2d(dtype=float),
        c_pen: wp.array2d(dtype=float),
        lane_stat: wp.array2d(dtype=wp.vec3),  # [pop, lanes] servo statistics of each lane
        # [pop, lanes] each lane's part of a sweep, combined after a barrier: the largest
        # tracking-servo impulse of the joints it solved (then the largest turn of its spheres
        # in the step), and the first and last joint its checks changed
        lane_peak: wp.array2d(dtype=float),
        lane_span: wp.array2d(dtype=wp.vec3i),
        # outputs
        com: wp.array2d(dtype=wp.vec3),  # [pop, steps+1]
        segs: wp.array3d(dtype=wp.vec3),  # [pop, steps+1, n_seg] when record_segments
        energy: wp.array2d(dtype=float),  # [pop, steps+1] J
        max_pen: wp.array(dtype=float),  # [pop] m
        max_excess: wp.array(dtype=float),  # [pop] rad
        max_speed: wp.array(dtype=float),  # [pop] m/s
        torque: wp.array2d(dtype=float),  # [pop, 2]: worst servo impulse / (tau_max h), share over
        prof: wp.array2d(dtype=wp.int64),  # [pop, N_PHASES + 2 + steps * substeps] (profile)
    ):
        s, lane = wp.tid()
        s = s + offset
        h = dt_control / float(substeps)
        inv_h = 1.0 / h
        inv_m = 1.0 / mass
        inertia = 0.4 * mass * radius * radius
        inv_i = 1.0 / inertia
        n_joints = n_seg - 1
        cap = n_seg * CONTACTS_PER_SEGMENT
        # generalised inverse masses of a point on the surface for a tangential / any direction
        w_tan = inv_m + radius * radius * inv_i
        lam_motor_max = tau_max * h * h
        rest_v = 2.0 * gravity * h  # below this approach speed contacts do not bounce
        tan_resolve = wp.tan(wp.min(limit + RESOLVE_EXCESS, 1.57))  # past_limit: a second step
        two_r = 2.0 * radius

        for i in range(lane, n_seg, wp.static(lanes)):
            xs[s, i] = wp.vec3((0.5 * float(n_seg - 1) - float(i)) * two_r, 0.0, radius + drop_height)
            qs[s, i] = wp.quat_identity()
            vs[s, i] = wp.vec3(0.0)
            ws[s, i] = wp.vec3(0.0)

        diag = wp.vec3(0.0)  # deepest overlap, joint excess, fastest sphere (state_worst)
        torque_worst = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
        n_servo = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
        servo_over = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
        nc = int(0)  # noqa: UP018, RUF046 (contacts this substep; counted on lane 0)

        if wp.static(profile):
            t_mark = wp.int64(0)
            t_mark = cycles()
        for step in range(n_steps + 1):
            if wp.static(coop):
                snake_sync(wp.static(lanes))
            # ---- diagnostics and recording at the control-step boundary
            if lane == 0:
                csum = wp.vec3(0.0)
                e_sum = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
                for i in range(n_seg):
                    x = xs[s, i]
                    v = vs[s, i]
                    w = ws[s, i]
                    csum = csum + x
                    e_sum = (
                        e_sum
                        + 0.5 * mass * wp.dot(v, v)
                        + 0.5 * inertia * wp.dot(w, w)
                        + mass * gravity * x[2]
                    )
                    if record_segments != 0:
                        segs[s, step, i] = x
                com[s, step] = csum / float(n_seg)
                energy[s, step] = e_sum
                diag = state_worst(xs, vs, qs, s, n_seg, radius, limit, box_lo, box_hi, n_boxes,
                                   diag)
            if step == n_steps:
                break
            if wp.static(coop):
                snake_sync(wp.static(lanes))
            if wp.static(profile):
                t_mark = tick(prof, s, lane, PH_DIAGNOSTICS, t_mark)

            for sub in range(substeps):
                # ---- predict
                i = lane
                while i < n_seg:
                    xps[s, i] = xs[s, i]
                    qps[s, i] = qs[s, i]
                    v = vs[s, i] - wp.vec3(0.0, 0.0, gravity * h)
                    vs[s, i] = v
                    xs[s, i] = xs[s, i] + v * h
                    qs[s, i] = rotate_by(qs[s, i], ws[s, i] * h)
                    i += wp.static(lanes)
                if wp.static(coop):
                    snake_sync(wp.static(lanes))
                if wp.static(profile):
                    t_mark = tick(prof, s, lane, PH_PREDICT, t_mark)

                # ---- contacts, position pass. Each body remembers its deepest static contact
                # (ground or box): the chain solve below may not move it along that normal, nor
                # slide its contact point while static friction holds, so joints and contacts do
                # not fight. Self contacts are not held: holding each of the two bodies in space
                # would make the contact an external anchor, through which the servos pushed the
                # snake along (energy from nowhere).
                if lane == 0:
                    nc = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                    i = int(0)  # noqa: UP018, RUF046
                    while i < 2 * n_seg:
                        b_f[s, i] = 0.0
                        b_pen[s, i] = 0.0
                        i += 1
                    nc = push_out_static(xs, vs, ws, b_n, b_f, b_pen, b_ci, c_a, c_b, c_n, c_lam,
                                         c_pen, c_vn, box_lo, box_hi, n_boxes, s, n_seg, nc, cap,
                                         radius, 0.0, radius, mass)
                if wp.static(coop):
                    snake_sync(wp.static(lanes))
                if wp.static(profile):
                    t_mark = tick(prof, s, lane, PH_STATIC_CONTACTS, t_mark)
                # The joint solve is one Newton step of the position constraints. Where it leaves
                # a joint more than RESOLVE_EXCESS past its limit (its linearisation was off: a
                # large swing, a wedge), a second step solves the hard rows alone (attachment,
                # twist and the limits, the servos as if dead, so that no servo exceeds its
                # torque) from the state the first reached; so does a first step cut short to
                # STEP_TURN_MAX.
                cut = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                for newton in range(2):
                    # ---- joints: attachment, twist, motors and limits of the whole chain, solved
                    # directly
                    j = lane
                    while j < n_joints:
                        a = j
                        b = j + 1
                        qa = qs[s, a]
                        qb = qs[s, b]
                        ra = rotate_x(qa, -radius)
                        rb = rotate_x(qb, radius)
                        att = (xs[s, a] + ra) - (xs[s, b] + rb)
                        ang3 = cardan_angles(qa, qb)
                        g = cardan_rows(qa, ang3)
                        ang = wp.vec2(ang3[0], ang3[1])
                        c = wp.spatial_vector(att[0], att[1], att[2], ang3[2], 0.0, 0.0)
                        mask = wp.spatial_vector(1.0, 1.0, 1.0, 1.0, 0.0, 0.0)
                        fix = wp.spatial_vector()
                        kind = wp.vec2(KIND_FREE, KIND_FREE)
                        if dead[j] == 0 and newton == 0:
                            # ODE-style motor: joint speed gain*(desired - angle at substep start)
                            ang0 = joint_angles(qps[s, a], qps[s, b])
                            sat = j_sat[s, j]
                            target = wp.vec2()
                            for k in range(2):
                                target[k] = servo_target(ang0[k], angles[s, step, j, k], gain, h,
                                                         limit)
                                c[4 + k] = ang[k] - target[k]
                                if sat[k] != 0.0 and sub > 0:
                                    # saturated in the last substep of this control step: start
                                    # from full torque (not after the desired angle has
                                    # changed: from a wrong guess there the active set could
                                    # settle on a wrong set, 3 of 1,024 high-frequency bang-bang
                                    # tables ran away)
                                    kind[k] = KIND_FORCE
                                    fix[4 + k] = sat[k] * lam_motor_max
                                else:
                                    mask[4 + k] = 1.0
                                    kind[k] = KIND_MOTOR
                        else:
                            for k in range(2):
                                if wp.abs(ang[k]) > limit:
                                    c[4 + k] = ang[k] - wp.sign(ang[k]) * limit
                                    mask[4 + k] = 1.0
                                    kind[k] = KIND_LIMIT
                        j_ra[s, j] = ra
                        j_rb[s, j] = rb
                        # rows in the order of the constraint vector: twist, horizontal, vertical
                        store33(j_g, s, j, wp.matrix_from_rows(
                            wp.vec3(g[2, 0], g[2, 1], g[2, 2]),
                            wp.vec3(g[0, 0], g[0, 1], g[0, 2]),
                            wp.vec3(g[1, 0], g[1, 1], g[1, 2]),
                        ))
                        j_c[s, j] = c
                        j_mask[s, j] = mask
                        j_fix[s, j] = fix
                        j_ang[s, j] = ang
                        j_kind[s, j] = kind
                        j += wp.static(lanes)
                    # J W J^T; a body held by a contact cannot move along its normal, and while the
                    # contact sticks its contact point cannot slide (released below when static
                    # friction cannot supply the tangential reaction). In the second step every
                    # held contact may slide: a hard limit outranks friction, and a chain held
                    # sticking over a box's edge could not be brought back within its limits
                    # (joint 10 left 121 mrad past, swinging back and forth until it flung the
                    # tail at 13 m/s; Scene.clutter, physics README, "Evidence")
                    i = lane
                    while i < n_seg:
                        if mu_s > 0.0:
                            b_f[s, 2 * i + 1] = b_f[s, 2 * i] * float(1 - newton)
                        held_inverse_mass(b_n, b_f, b_ll, b_la, b_aa, s, i, radius, inv_m, inv_i,
                                          w_tan)
                        b_rel[s, i] = 1  # every joint's blocks are new
                        i += wp.static(lanes)
                    if wp.static(coop):
                        snake_sync(wp.static(lanes))
                    if wp.static(profile):
                        t_mark = tick(prof, s, lane, PH_JOINT_ROWS, t_mark)
                    # block Cholesky of the tridiagonal J W J^T dlam = -C, eliminated from both ends
                    # of the chain towards the middle joint at once (a twisted factorisation: half
                    # the serial recursion), only where something changed: the head side from joint
                    # `top` to `mid`, the tail side from `bot` to `mid`, the middle always; the
                    # terms only of the joints `t_lo`..`t_hi` whose terms changed (all at first).
                    # Rows that are free or force-limited are identity rows carrying their fixed
                    # lambda.
                    mid = n_joints // 2
                    top = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                    bot = n_joints - 1
                    t_lo = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                    t_hi = n_joints - 1
                    peak = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
                    span = wp.vec3i(n_joints, -1, 0)
                    for sweep in range(sweeps):
                        # the blocks of the joints at bodies whose held contacts changed (all at
                        # first)
                        # (with ``carry_gram``, J W of a joint is carried to the next one)
                        jw1 = wp.mat33(0.0)
                        jw2 = wp.mat33(0.0)
                        jw3 = wp.mat33(0.0)
                        jw4 = wp.mat33(0.0)
                        done = int(-2)  # noqa: UP018 (a typed, mutable Warp local)
                        j = lane
                        while j < n_joints:
                            if wp.static(prefetch > 0):
                                prefetch_gram(j_ra, j_rb, j_g, b_ll, b_la, b_aa, b_rel, s,
                                              wp.min(j + wp.static(prefetch * lanes),
                                                     n_joints - 1), wp.static(coop))
                            if b_rel[s, j] + b_rel[s, j + 1] > 0:
                                whole = True  # with ``skip_unread``, for the chain's ends only
                                if wp.static(skip_unread):
                                    whole = j == 0 or j == n_joints - 1
                                if wp.static(carry_gram and not coop):
                                    jw1, jw2, jw3, jw4 = chain_gram(
                                        j_ra, j_rb, j_g, b_ll, b_la, b_aa, j_d, j_b, s, j,
                                        True, done == j - 1, whole, jw1, jw2, jw3, jw4)
                                    done = j
                                else:
                                    chain_gram(j_ra, j_rb, j_g, b_ll, b_la, b_aa, j_d, j_b, s, j,
                                               wp.static(not coop), False, whole, jw1, jw2, jw3,
                                               jw4)
                            j += wp.static(lanes)
                        if wp.static(coop):
                            snake_sync(wp.static(lanes))
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_GRAM, t_mark)
                            if lane == 0:  # the solver's effort: sweeps (in all, and in this
                                # substep), and rows each refactors
                                prof[s, N_PHASES] = prof[s, N_PHASES] + wp.int64(1)
                                prof[s, N_PHASES + 1] = (prof[s, N_PHASES + 1]
                                                         + wp.int64(bot - top + 1))
                                col = N_PHASES + 2 + step * substeps + sub
                                prof[s, col] = prof[s, col] + wp.int64(1)
                        # each changed joint's own terms ...
                        j = t_lo + lane
                        while j < t_hi + 1:
                            if wp.static(prefetch > 0):
                                prefetch_terms(j_d, j_b, j_c, j_mask, j_fix, s,
                                               wp.min(j + wp.static(prefetch * lanes), t_hi),
                                               n_joints, wp.static(coop))
                            m = j_mask[s, j]
                            f = j_fix[s, j]
                            af = mul_servo(load66(j_d, s, j), f, 0)
                            if j > 0:
                                af = af + mul_servo(load66(j_b, s, j), j_fix[s, j - 1], 1)
                                if wp.static(store_masked):
                                    j_bm[s, j] = masked_coupling(j_b, j_mask, s, j)
                            if j < n_joints - 1:
                                af = af + mul_servo(load66(j_b, s, j + 1), j_fix[s, j + 1], 0)
                            j_rhs[s, j] = wp.cw_mul(m, -j_c[s, j] - af) + wp.cw_mul(ONES6 - m, f)
                            if wp.static(store_masked):
                                j_dm[s, j] = mask_sym(load66(j_d, s, j), m)
                            j += wp.static(lanes)
                        if wp.static(coop):
                            snake_sync(wp.static(lanes))
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_TERMS, t_mark)
                        # ... then the two recursions towards the middle: step t < n_top
                        # eliminates head-side joint top + t into its successor, the others
                        # tail-side joints from bot down; lane 0 takes the head side, lane 1 the
                        # tail side (one thread both, one after the other). One loop body for both
                        # sides keeps the kernel's registers (ptxas, sm_90: 1,200 bytes of spill
                        # stores with a loop each, 748 with one).
                        n_top = mid - top
                        steps_t = end_steps(lane, wp.static(lanes), n_top, n_top + bot - mid)
                        t = steps_t[0]
                        while t < steps_t[1]:
                            j = top + t  # as recursion_joint, inline (see there)
                            nb = j - 1  # the neighbour already factored
                            edge = j
                            if t >= n_top:
                                j = bot - (t - n_top)
                                nb = j + 1
                                edge = j + 1
                            if wp.static(prefetch > 0):
                                prefetch_step(j_d, j_b, j_dm, j_bm, j_mask, j_rhs, s,
                                              recursion_joint(
                                                  wp.min(t + wp.static(prefetch),
                                                         steps_t[1] - 1), top, bot, n_top),
                                              n_joints, wp.static(store_masked))
                            if wp.static(store_masked):
                                dm = j_dm[s, j]
                            else:
                                dm = wp.static(masked_d)(j_d, j_mask, s, j)
                            rhs = j_rhs[s, j]
                            if nb >= 0 and nb < n_joints:
                                if wp.static(store_masked):
                                    cb = j_bm[s, edge]
                                else:
                                    cb = wp.static(masked_b)(j_b, j_mask, s, edge)
                                if t >= n_top:
                                    cb = wp.transpose(cb)
                                dm, rhs = couple(j_l, j_x, j_y, s, nb, edge, cb, dm, rhs)
                            factor(j_l, j_y, s, j, dm, rhs)
                            t += 1
                        if wp.static(coop):
                            snake_sync(wp.static(lanes))
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_RECURSION, t_mark)
                        if lane == 0:
                            if wp.static(store_masked):
                                dm = j_dm[s, mid]
                            else:
                                dm = wp.static(masked_d)(j_d, j_mask, s, mid)
                            rhs = j_rhs[s, mid]
                            if mid > 0:
                                if wp.static(store_masked):
                                    cb = j_bm[s, mid]
                                else:
                                    cb = wp.static(masked_b)(j_b, j_mask, s, mid)
                                dm, rhs = couple(j_l, j_x, j_y, s, mid - 1, mid, cb, dm, rhs)
                            if mid < n_joints - 1:
                                if wp.static(store_masked):
                                    cb = j_bm[s, mid + 1]
                                else:
                                    cb = wp.static(masked_b)(j_b, j_mask, s, mid + 1)
                                dm, rhs = couple(j_l, j_x, j_y, s, mid + 1, mid + 1,
                                                 wp.transpose(cb), dm, rhs)
                            factor(j_l, j_y, s, mid, dm, rhs)
                            lam_mid = upper_solve(load66(j_l, s, mid), j_y[s, mid])
                            j_lam[s, mid] = lam_mid
                            peak = servo_peak(0.0, lam_mid, j_kind[s, mid])
                        if wp.static(coop):
                            snake_sync(wp.static(lanes))
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_MIDDLE, t_mark)
                        # back substitution from the middle outwards: step u < mid solves head-side
                        # joint mid - 1 - u, the others tail-side joints from mid + 1 on
                        # (with the tracking servos' largest impulse, for the clamping below)
                        if lane != 0:
                            peak = 0.0
                        steps_u = end_steps(lane, wp.static(lanes), mid, n_joints - 1)
                        for u in range(steps_u[0], steps_u[1]):
                            j = mid - 1 - u  # as back_joint, inline (see there)
                            nb = j + 1  # the neighbour already solved, towards the middle
                            edge = j + 1
                            if u >= mid:
                                j = u + 1
                                nb = j - 1
                                edge = j
                            if wp.static(prefetch > 0):
                                prefetch_back(j_l, j_x, j_y, j_kind, s, back_joint(
                                    wp.min(u + wp.static(prefetch), steps_u[1] - 1), mid))
                            peak = servo_peak(peak,
                                              back_solve(j_l, j_x, j_y, j_lam, s, j, edge,
                                                         j_lam[s, nb]),
                                              j_kind[s, j])
                        if wp.static(coop):
                            lane_peak[s, lane] = peak
                            snake_sync(wp.static(lanes))
                            peak = wp.max(lane_peak[s, 0], lane_peak[s, 1])  # the solving lanes
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_BACK_SUBSTITUTION, t_mark)
                        if sweep == sweeps - 1:
                            break
                        span = wp.vec3i(n_joints, -1, 0)
                        # a contact that the joints would pull away from lets go; one whose
                        # tangential reaction exceeds the static cone slides (dynamic friction:
                        # velocity pass)
                        i = lane
                        while i < n_seg:
                            if wp.static(prefetch > 0):
                                prefetch_push(j_ra, j_rb, j_g, j_lam, b_f, b_n, s,
                                              wp.min(i + wp.static(prefetch * lanes), n_seg - 1),
                                              n_joints, wp.static(coop))
                            released = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                            if b_f[s, 2 * i] > 0.0:
                                pi = body_push(j_ra, j_rb, j_g, j_lam, s, i, n_joints)
                                lin = wp.vec3(pi[0], pi[1], pi[2])
                                nrm = b_n[s, 2 * i]
                                pn = wp.dot(lin, nrm)
                                if pn > 0.0:
                                    b_f[s, 2 * i] = 0.0
                                    b_f[s, 2 * i + 1] = 0.0
                                    released = 1
                                elif b_f[s, 2 * i + 1] > 0.0:
                                    ang_i = wp.vec3(pi[3], pi[4], pi[5])
                                    rt = (
                                        inv_m * (lin - nrm * pn)
                                        + inv_i * wp.cross(ang_i, nrm * (-radius))
                                    ) / w_tan
                                    if wp.length(rt) > mu_s * (c_lam[s, b_ci[s, 2 * i]] - pn):
                                        b_f[s, 2 * i + 1] = 0.0
                                        released = 1
                                if released != 0:
                                    held_inverse_mass(
                                        b_n, b_f, b_ll, b_la, b_aa, s, i, radius, inv_m, inv_i,
                                        w_tan
                                    )
                                    # the blocks of its joints change (the next sweep recomputes
                                    # them)
                                    span = span_of(span, wp.max(i - 1, 0), wp.min(i, n_joints - 1))
                            b_rel[s, i] = released
                            i += wp.static(lanes)
                        # clamping every servo over its limit at once overshoots (with its
                        # neighbours clamped too, most would then carry their joints past their
                        # targets): only those at least halfway from the limit to the worst excess
                        # (of the solve, in the back substitution) are clamped (3.8 -> 3.5 sweeps a
                        # substep; physics README, "Fewer sweeps"). One division, not one a servo:
                        # it rounds monotonically, so max(|lam|) / limit = max(|lam| / limit)
                        # exactly
                        worst = wp.max(1.0, peak / lam_motor_max)
                        clamp_at = lam_motor_max * 0.5 * (1.0 + worst)
                        # the first solve holds every contact as sticking, which asks the servos
                        # for more than the chain needs once the sliding ones let go: when the
                        # first check releases a contact, the servo and limit rows wait for the
                        # next solve (clamping them from that solve, most were freed again: 5.9
                        # sweeps a substep, 3.8 now; physics README, "Fewer sweeps")
                        check_rows = int(1)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                        if wp.static(coop):
                            snake_sync(wp.static(lanes))
                        if sweep == 0:
                            i = int(0)  # noqa: UP018, RUF046
                            while i < n_seg:
                                if b_rel[s, i] != 0:
                                    check_rows = 0
                                i += 1
                        # active set: motor torque limits, then angle limits of unpowered axes
                        j = lane
                        while j < n_joints:
                            changed = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                            if check_rows != 0:
                                if wp.static(prefetch > 0):
                                    prefetch_rows(j_d, j_b, j_lam, j_kind, j_mask, j_fix, j_c,
                                                  j_ang, s, wp.min(j + wp.static(prefetch * lanes),
                                                                   n_joints - 1),
                                                  n_joints, wp.static(coop))
                                lam = j_lam[s, j]
                                kind = j_kind[s, j]
                                mask = j_mask[s, j]
                                fix = j_fix[s, j]
                                c = j_c[s, j]
                                ang = j_ang[s, j]
                                # the servo rows of J W J^T lambda: how far the solve moves each
                                # angle
                                dc = servo_rows(load66(j_d, s, j), lam, 0)
                                if j > 0:
                                    dc = dc + servo_rows(load66(j_b, s, j), j_lam[s, j - 1], 1)
                                if j < n_joints - 1:
                                    dc = dc + servo_rows(load66(j_b, s, j + 1), j_lam[s, j + 1], 0)
                                for k in range(2):
                                    row = 4 + k
                                    if kind[k] == KIND_MOTOR:
                                        over = wp.abs(lam[row])
                                        if over > lam_motor_max and over >= clamp_at:
                                            kind[k] = KIND_FORCE
                                            mask[row] = 0.0
                                            fix[row] = wp.sign(lam[row]) * lam_motor_max
                                            changed = 1
                                    elif (kind[k] == KIND_FORCE
                                          and fix[row] * (c[row] + dc[k]) > 0.0):
                                        # full torque would carry the joint past its servo target
                                        kind[k] = KIND_MOTOR
                                        mask[row] = 1.0
                                        fix[row] = 0.0
                                        changed = 1
                                    elif kind[k] != KIND_LIMIT:
                                        pred = ang[k] + dc[k]
                                        if wp.abs(pred) > limit:
                                            kind[k] = KIND_LIMIT
                                            mask[row] = 1.0
                                            fix[row] = 0.0
                                            c[row] = ang[k] - wp.sign(pred) * limit
                                            changed = 1
                                    elif (lam[row] * (ang[k] - c[row]) > 0.0
                                          and c[row] * (ang[k] - c[row])
                                          < -LIMIT_PULL_MAX * limit * limit):
                                        # a limit row that pulls its joint to the limit from
                                        # far inside was set by an unsettled solve's prediction
                                        # and would jerk the joint into the limit in one substep
                                        # (0.63 rad once, the chain then blew up: physics README,
                                        # "Not done"): it holds the joint where it is instead,
                                        # for the rest of the substep. (Letting it go to the
                                        # servo made the joint free to pass the limit, or,
                                        # caught again, to chatter; in the tunnel the walls then
                                        # drove the chain to 3e5 J.)
                                        changed = 1
                                        c[row] = 0.0
                                if changed != 0:
                                    j_kind[s, j] = kind
                                    j_mask[s, j] = mask
                                    j_fix[s, j] = fix
                                    j_c[s, j] = c
                                    # its rows touch its neighbours' too
                                    span = span_of(span, wp.max(j - 1, 0),
                                                   wp.min(j + 1, n_joints - 1))
                            j += wp.static(lanes)
                        # which terms the next sweep recomputes (the span of every lane's
                        # changes) and where it refactors from (that span and the middle)
                        if wp.static(coop):
                            lane_span[s, lane] = span
                            snake_sync(wp.static(lanes))
                            for k in range(wp.static(lanes)):
                                part = lane_span[s, k]
                                if part[2] != 0:
                                    span = span_of(span, part[0], part[1])
                        if wp.static(profile):
                            t_mark = tick(prof, s, lane, PH_ACTIVE_SET, t_mark)
                        if span[2] == 0:
                            break
                        t_lo = span[0]
                        t_hi = span[1]
                        top = wp.min(t_lo, mid)
                        bot = wp.max(t_hi, mid)
                    # the step is trusted as far as its linearisation: where it would turn a
                    # sphere more than STEP_TURN_MAX, the whole step is scaled back (a damped
                    # Newton step: held normals and sticking contact points still do not move)
                    turn = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
                    i = lane
                    while i < n_seg:
                        imp = body_push(j_ra, j_rb, j_g, j_lam, s, i, n_joints)
                        dtheta = held_turn(load33(b_la, s, i), load33(b_aa, s, i), imp)
                        turn = wp.max(turn, wp.length(dtheta))
                        if wp.static(keep_push):
                            b_imp[s, i] = imp
                            b_turn[s, i] = dtheta
                        i += wp.static(lanes)
                    if wp.static(coop):
                        snake_sync(wp.static(lanes))  # every lane has read the sweep's peaks
                        lane_peak[s, lane] = turn
                        snake_sync(wp.static(lanes))
                        for k in range(wp.static(lanes)):
                            turn = wp.max(turn, lane_peak[s, k])
                    damp = float(1.0)  # noqa: UP018 (a typed, mutable Warp local)
                    if turn > STEP_TURN_MAX:
                        damp = STEP_TURN_MAX / turn
                        cut = 1
                    i = lane
                    while i < n_seg:
                        if wp.static(keep_push):
                            imp = b_imp[s, i]
                        else:
                            imp = body_push(j_ra, j_rb, j_g, j_lam, s, i, n_joints)
                        if damp < 1.0:
                            imp = imp * damp
                        lin = wp.vec3(imp[0], imp[1], imp[2])
                        ang_i = wp.vec3(imp[3], imp[4], imp[5])
                        # a held contact takes the normal push of the joints: it adds to its normal
                        # force
                        if b_f[s, 2 * i] > 0.0:
                            ci = b_ci[s, 2 * i]
                            c_lam[s, ci] = c_lam[s, ci] + wp.max(-wp.dot(lin, b_n[s, 2 * i]), 0.0)
                        la = load33(b_la, s, i)
                        dx_lin = load33(b_ll, s, i) @ lin
                        dx_ang = la @ ang_i
                        if wp.static(keep_push):
                            dtheta = b_turn[s, i]
                            if damp < 1.0:
                                dtheta = held_turn(la, load33(b_aa, s, i), imp)
                        else:
                            dtheta = held_turn(la, load33(b_aa, s, i), imp)
                        xs[s, i] = xs[s, i] + dx_lin + dx_ang
                        qs[s, i] = rotate_by(qs[s, i], dtheta)
                        if newton == 1:  # a correction of the first step, not motion: the
                            # previous positions move with it (the velocity stays the first's)
                            xps[s, i] = xps[s, i] + dx_lin + dx_ang
                            qps[s, i] = rotate_by(qps[s, i], dtheta)
                        i += wp.static(lanes)
                    if newton == 0:  # the servos: the first step's impulses
                        j = lane
                        while j < n_joints:
                            lam = j_lam[s, j]
                            kind = j_kind[s, j]
                            sat = wp.vec2(0.0, 0.0)
                            for k in range(2):
                                if kind[k] == KIND_FORCE:
                                    sat[k] = wp.sign(lam[4 + k])
                                if kind[k] == KIND_MOTOR or kind[k] == KIND_FORCE:
                                    # the servo's impulse against its limit (above 1 only where the
                                    # active set did not settle within its sweeps)
                                    ratio = wp.abs(lam[4 + k]) / lam_motor_max
                                    torque_worst = wp.max(torque_worst, ratio)
                                    n_servo += 1.0
                                    if ratio > 1.05:
                                        servo_over += 1.0
                            j_sat[s, j] = sat
                            j += wp.static(lanes)
                    if wp.static(coop):
                        snake_sync(wp.static(lanes))
                    if wp.static(profile):
                        t_mark = tick(prof, s, lane, PH_APPLY, t_mark)
                    if newton == 0:
                        past = int(0)  # noqa: UP018, RUF046 (a typed, mutable Warp local)
                        j = int(0)  # noqa: UP018, RUF046
                        while j < n_joints:  # every lane, after the barrier: the same
                            past = past + past_limit(qs[s, j], qs[s, j + 1], tan_resolve)
                            j += 1
                        if past == 0 and cut == 0:
                            break

                # ---- self contacts (|i - k| >= 3), after the joints: pushed apart, equal and
                # opposite
                if lane == 0:
                    nc = push_apart_self(xs, qs, xps, qps, vs, ws, c_a, c_b, c_n, c_lam, c_pen,
                                         c_vn, s, n_seg, nc, cap, radius, mass, inv_i, w_tan,
                                         mu_hold, limit)
                    # ground catch: a sphere the joints or the self contacts drove deeper than
                    # CATCH_DEPTH radii into the ground in this substep (not, or no longer, held
                    # by a ground contact) is lifted back to that depth, as a contact (friction
                    # and the restitution cap in the velocity pass; its offer of a held slot is
                    # void, the slots serve the joint solve); the next contact pass does the rest
                    # (and the same for the boxes near the chain, whose walls can trap a sphere the
                    # joints press into them: the tunnel's reached 7.7 mm)
                    # A sphere the catch moves may be pushed into another segment (a coil the
                    # tunnel's walls press together: 8.95 mm): the self contacts are pushed apart
                    # again, and the catch repeated, CATCH_ROUNDS times at most
                    for catch_round in range(CATCH_ROUNDS):
                        caught = nc
                        nc = push_out_static(xs, vs, ws, b_n, b_f, b_pen, b_ci, c_a, c_b, c_n,
                                             c_lam, c_pen, c_vn, box_lo, box_hi, n_boxes, s,
                                             n_seg, nc, cap, radius * (1.0 - CATCH_DEPTH),
                                             radius * CATCH_DEPTH, radius, mass)
                        if nc == caught:
                            break
                        nc = push_apart_self(xs, qs, xps, qps, vs, ws, c_a, c_b, c_n, c_lam,
                                             c_pen, c_vn, s, n_seg, nc, cap, radius, mass,
                                             inv_i, w_tan, mu_hold, limit)
                if wp.static(coop):
                    snake_sync(wp.static(lanes))
                if wp.static(profile):
                    t_mark = tick(prof, s, lane, PH_SELF_CONTACTS, t_mark)

                # ---- velocities from positions
                i = lane
                while i < n_seg:
                    vs[s, i] = (xs[s, i] - xps[s, i]) * inv_h
                    dq = qs[s, i] * wp.quat_inverse(qps[s, i])
                    w = wp.vec3(dq[0], dq[1], dq[2]) * (2.0 * inv_h)
                    if dq[3] < 0.0:
                        w = -w
                    ws[s, i] = w
                    i += wp.static(lanes)
                if wp.static(coop):
                    snake_sync(wp.static(lanes))
                if wp.static(profile):
                    t_mark = tick(prof, s, lane, PH_VELOCITIES, t_mark)

                # ---- velocity pass: dynamic friction and restitution
                if lane == 0:
                    for ci in range(nc):
                        a = c_a[s, ci]
                        b = c_b[s, ci]
                        n = c_n[s, ci]
                        ra = n * (-radius)
                        rb = n * radius
                        va = vs[s, a]
                        wa = ws[s, a]
                        vrel = va + wp.cross(wa, ra)
                        scale = float(1.0)  # static: one body  # noqa: UP018
                        mus = mu_s
                        mud = mu_d
                        vb = wp.vec3(0.0)
                        wb = wp.vec3(0.0)
                        if b >= 0:
                            vb = vs[s, b]
                            wb = ws[s, b]
                            vrel = vrel - (vb + wp.cross(wb, rb))
                            scale = 2.0
                            mus = mu_s_self
                            mud = mu_d_self
                        vn = wp.dot(vrel, n)
                        vt = vrel - n * vn
                        vtl = wp.length(vt)
                        p = wp.vec3(0.0)
                        if vtl > 1.0e-9:
                            jt = vtl / (scale * w_tan)  # sticks if the static cone allows it
                            if jt > mus * c_lam[s, ci] * inv_h:
                                jt = wp.min(jt, mud * c_lam[s, ci] * inv_h)
                            p = vt * (-jt / vtl)
                        vn_pre = c_vn[s, ci]
                        vn_target = float(0.0)  # noqa: UP018 (a typed, mutable Warp local)
                        if vn_pre < -rest_v:
                            vn_target = -restitution * vn_pre
                        dvn = vn_target - vn
                        if dvn < 0.0:
                            # remove only the separation speed the penetration fix itself created
                            dvn = -wp.min(-dvn, c_pen[s, ci] * inv_h)
                        p = p + n * (dvn / (scale * inv_m))
                        vs[s, a] = va + p * inv_m
                        wa = wa + wp.cross(ra, p) * inv_i
                        if b >= 0:
                            vs[s, b] = vb - p * inv_m
                            wb = wb - wp.cross(rb, p) * inv_i
                        if mu_roll > 0.0:
                            # rolling resistance: an angular impulse against the relative rolling
                            # (the tangential part of the relative spin), at most mu_r times the
                            # normal impulse, never reversing it; spin about the normal stays free
                            wrel = wa - wb
                            wroll = wrel - n * wp.dot(wrel, n)
                            wl = wp.length(wroll)
                            if wl > 1.0e-9:
                                lmag = wp.min(wl * inertia / scale, mu_roll * c_lam[s, ci] * inv_h)
                                lr = wroll * (-lmag / wl)
                                wa = wa + lr * inv_i
                                if b >= 0:
                                    wb = wb - lr * inv_i
                        ws[s, a] = wa
                        if b >= 0:
                            ws[s, b] = wb
                    joint_stops(qs, ws, s, n_seg, limit, h)
                if wp.static(coop):
                    snake_sync(wp.static(lanes))
                if wp.static(profile):
                    t_mark = tick(prof, s, lane, PH_VELOCITY_PASS, t_mark)
                if wp.static(audit):  # the diagnostics at every substep's end, not only the samples
                    if lane == 0:
                        diag = state_worst(xs, vs, qs, s, n_seg, radius, limit, box_lo, box_hi,
                                           n_boxes, diag)
                    if wp.static(coop):  # the other lanes' next prediction moves the bodies
                        snake_sync(wp.static(lanes))

        # servo statistics were gathered on every lane; the rest on lane 0
        if wp.static(coop):
            lane_stat[s, lane] = wp.vec3(torque_worst, n_servo, servo_over)
            snake_sync(wp.static(lanes))
            if lane == 0:
                for k in range(1, wp.static(lanes)):
                    st = lane_stat[s, k]  # counts of at most 2^24: sums exact in any order
                    torque_worst = wp.max(torque_worst, st[0])
                    n_servo += st[1]
                    servo_over += st[2]
        if lane == 0:
            max_pen[s] = diag[0]
            max_excess[s] = diag[1]
            max_speed[s] = diag[2]
            torque[s, 0] = torque_worst
            torque[s, 1] = servo_over / wp.max(n_servo, 1.0)

    # the 3x3 blocks' dtype is this call's (the signature's annotations are strings, evaluated
    # with the closure's variables only, and the body never names ``m33``)
    simulate_snakes.__annotations__.update(
        dict.fromkeys(("b_ll", "b_la", "b_aa", "j_g"), wp.array2d(dtype=m33)))
    kernel = wp.kernel(simulate_snakes, name=f"simulate_snakes_{lanes}{suffix}",
                       module="unique" if coop or profile or fast_math or audit or build
                       or store_masked or padded or not carry_gram or not keep_push
                       or not skip_unread or not skip_ones or not lean_index or prefetch
                       else None,
                       enable_backward=False, **build)
    options = {"extra_build_options": INDEXING if lean_index else wp.ModuleBuildOptions()}
    wp.set_module_options(options | ({"fast_math": True} if fast_math else {}),
                          module=kernel.module)
    return kernel


# the one-thread kernel is defined at import, in this module (``wp.compile_aot_module`` of it)
simulate_kernel(1)
