"""Host side of the physics: validates inputs, allocates, launches one kernel for the population."""

from __future__ import annotations

import itertools
import os
import threading
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
import warp as wp

from snakewarp.physics._kernels import (
    CONTACTS_PER_SEGMENT,
    MAT34,
    OFFSET32_LIMIT,
    PHASES,
    simulate_kernel,
)
from snakewarp.scene import Scene
from snakewarp.snake import SnakeConfig

__all__ = ["Rollout", "check_device", "physics_fingerprint", "simulate"]

_LOCK = threading.Lock()
#: scratch layout: "auto" (interleaved on CUDA, per snake on CPU), or forced "snake" /
#: "interleaved" (tests check that both give the same result; bench/block_dim.py compares)
_LAYOUT: Literal["auto", "snake", "interleaved"] = "auto"
#: masked blocks of the chain solve: "stored" by the terms phase, or "computed" where the
#: recursion uses them (``simulate_kernel``'s ``store_masked``: the same bits, checked on the
#: CPU by a test and on an H200 by bench/same_bits.py; bench/cuda_options.py times both);
#: "auto": computed for CUDA launches of one thread a snake (fewer stores: 1.08x at 20,000
#: snakes on an H200) and the CPU (with ``skip_ones``: 3.7 % fewer instructions), stored for
#: the lanes (0.97-1.00x there)
_MASKED: Literal["auto", "stored", "computed"] = "auto"
_LOADED: set[tuple[str, str, int | None]] = set()
#: registers per thread of the kernel on sm_90 (cuobjdump -res-usage: 255), so at most
#: 65536 / 255 threads per block
MAX_BLOCK_DIM = 256
#: threads per snake a launch may use (aligned lanes of one warp, ``snake_sync``)
LANES = (1, 2, 4, 8, 16, 32)
#: warp schedulers of one SM (Volta to Hopper)
SCHEDULERS_PER_SM = 4


@dataclass(frozen=True)
class Rollout:
    """Result of one ``simulate`` call for a population of ``pop`` snakes.

    com: float32 [pop, steps+1, 3] centre of mass (m) at each control step, index 0 = start.
    segments: float32 [pop, steps+1, n_segments, 3] sphere centres (m), or None unless recorded.
    energy_j: float32 [pop, steps+1] kinetic + gravitational potential energy (J).
    max_penetration_m: float32 [pop] deepest overlap with ground, boxes or own segments seen
        at the control-step samples (m); audited (``simulate(..., audit=True)``), at the end of
        every substep.
    max_joint_excess_rad: float32 [pop] worst |joint angle| beyond the limit (rad), same samples.
    max_speed_m_s: float32 [pop] fastest sphere centre at the samples (m/s).
    max_torque_ratio: float32 [pop] worst servo impulse of any substep over its limit
        ``max_torque_nm * h`` (1 = saturated; above 1 where the joint solve's active set did not
        settle within its sweeps, see the physics README).
    over_torque_share: float32 [pop] share of servo-substeps above 1.05 times the limit.
    phase_cycles: int64 [pop, len(PHASES)] clock cycles of each snake's first lane in each
        phase of the kernel, or None unless profiled (``simulate(..., profile=True)``).
    solver_sweeps: int64 [pop, 2] the joint solve's active-set sweeps over the trial and the
        block rows they refactored, or None unless profiled.
    substep_sweeps: int64 [pop, steps * substeps] the sweeps of each substep, or None unless
        profiled (on a GPU, a warp's snakes wait for its slowest one: bench/phases.py).
    """

    com: np.ndarray
    segments: np.ndarray | None
    energy_j: np.ndarray
    max_penetration_m: np.ndarray
    max_joint_excess_rad: np.ndarray
    max_speed_m_s: np.ndarray
    max_torque_ratio: np.ndarray | None = None
    over_torque_share: np.ndarray | None = None
    phase_cycles: np.ndarray | None = None
    solver_sweeps: np.ndarray | None = None
    substep_sweeps: np.ndarray | None = None


def _check_fits(pop: int, bytes_per_snake: int, device: str) -> None:
    """Refuse, with the largest population that would fit, a population whose arrays would not
    fit the device's free memory (the GPU's, or the host's available RAM on CPU)."""
    dev = wp.get_device(device)
    if dev.is_cpu:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    else:
        free = dev.free_memory
    need = pop * bytes_per_snake
    if need > 0.9 * free and not dev.is_cpu and wp.is_mempool_enabled(dev):
        # arrays of earlier launches, once freed, stay reserved by Warp's memory pool and do
        # not count as free: hand them back to the driver (at the next synchronisation) first
        keep = wp.get_mempool_release_threshold(dev)
        wp.set_mempool_release_threshold(dev, 0)
        wp.synchronize_device(dev)
        wp.set_mempool_release_threshold(dev, keep)
        free = dev.free_memory
    if need > 0.9 * free:
        raise MemoryError(
            f"simulate: {pop} snakes need {need / 2**30:.1f} GiB on {device} but "
            f"{free / 2**30:.1f} GiB are free; at most about {int(0.9 * free // bytes_per_snake)}"
            " snakes fit in one call"
        )


def cuda_block_dim(pop: int, sm_count: int) -> int:
    """Threads per block for ``pop`` snakes on a GPU of ``sm_count`` multiprocessors.

    Each thread simulates one snake serially, so a launch is bound by the latency of the
    slowest SM's warps, and a warp is slower the more of its lanes diverge (contacts, active
    sets and loop lengths differ between snakes). Measured on an H200 (bench/block_dim.py,
    docs/results/h200-2026-12-12): the best shape gives every SM about one warp per scheduler,
    as narrow as the population allows (200 snakes: 1 per block, 6.0x Warp's default of 256;
    4,000: 8, 3.1x), and once that would need warps wider than 32 lanes, one block per SM, so
    that no SM gets an extra block (20,000: 152, 1.3x; 64 or 128 per block leave some SMs with
    one block more and lose).

    Every block size is a compile of its own (~30 s on first use), so sizes are rounded up: to
    a power of two up to a warp, then to whole warps (at most 13 variants; one block per SM
    still holds, and the warps per SM are the same).
    """
    sms = max(sm_count, 1)
    per_sm = -(-pop // sms)
    if per_sm <= SCHEDULERS_PER_SM * 32:
        narrow = -(-pop // (SCHEDULERS_PER_SM * sms))
        return 1 << (narrow - 1).bit_length()
    return min(-(-per_sm // 32) * 32, MAX_BLOCK_DIM)


#: Hybrid launches ("cuda:N+cpu"): the GPU's shortest launch takes as long as a host core
#: needs for this many snakes (H200 with 16 host cores, bench/throughput.py,
#: docs/results/h200-2026-12-13: 0.55 s per 9 s trial for 200 snakes, against 133 ms per
#: snake-trial on each of 15 busy host threads) ...
HOST_SNAKES_PER_CORE = 4
#: ... and a saturated GPU simulates as many snakes at once as this many host cores per SM
#: (same H200: about 1,500 snakes per second from 4,000 on, against 7.5 per second on a core;
#: 132 SMs). Checked on an H100 with 16 host cores after the solver needed fewer sweeps
#: (docs/results/h100-2026-12-13): 0.44 s for 200 snakes, 103 ms per snake-trial a core (4
#: again), 4,000 snakes in 2.27 s (1.38); with 1.38 the hybrid took the same 1.34 s for 2,000.
#: Again for the default fast_math build (H200, docs/results/h200-2026-12-13c): measured 4.89 and
#: 1.52, and the kept 4 and 1.5 were as fast or faster at 200, 2,000 and 4,000 snakes.
GPU_CORES_PER_SM = 1.5


def host_share(pop: int, host_cores: int, sm_count: int) -> int:
    """How many of ``pop`` snakes a hybrid launch runs on ``host_cores`` CPU threads (the last
    ones; the GPU takes the rest). A pure function of its arguments, so a hybrid run repeats
    bit for bit on the same machine.

    A GPU launch costs at least one thread's latency (about ``HOST_SNAKES_PER_CORE`` host
    snake-trials), so a population the host finishes in that time stays on the host. Above
    it, the host takes at least that many per core, or its share of the throughput, whichever
    is more.
    """
    cores = max(host_cores, 1)
    if -(-pop // cores) <= HOST_SNAKES_PER_CORE:
        return pop
    gpu_cores = GPU_CORES_PER_SM * max(sm_count, 1)
    return min(pop, max(cores * HOST_SNAKES_PER_CORE, round(pop * cores / (cores + gpu_cores))))


def check_device(device: str) -> None:
    """Raise ValueError, naming the devices Warp sees, unless every part of ``device`` ("cpu",
    "cuda:N" or "cuda:N+cpu") exists on this machine."""
    for part in device.split("+"):
        try:
            wp.get_device(part)
        except (ValueError, RuntimeError):
            seen = ", ".join(d.alias for d in wp.get_devices())
            raise ValueError(f"device {device!r}: {part} is not available on this machine "
                             f"(Warp sees: {seen})") from None


def cuda_launch(pop: int, sm_count: int, lanes: int | None = None) -> tuple[int, int]:
    """(threads per snake, threads per block) of a launch of ``pop`` snakes on a GPU of
    ``sm_count`` multiprocessors (``lanes``: given, else chosen).

    While every snake can have a warp of one of the SM's schedulers to itself, it gets
    ``COOP_LANES`` threads in a block of its own. Beyond that, snakes share whole warps: lanes
    double, up to ``SHARED_LANES``, while the launch still gives each scheduler one warp, and a
    warp carries ``32 / lanes`` snakes through the serial parts side by side. With one thread
    per snake the block size is ``cuda_block_dim``'s.

    Measured on an H200 (132 SMs; bench/lanes.py, docs/results/h200-2026-12-13; 180 steps,
    seconds per trial, lanes x threads per block):

    ======  =====================  ================  ================  ====================
    pop     1 thread per snake     16 x 16           8 x 32            4 x 32
    ======  =====================  ================  ================  ====================
    200     1.47                   **0.55**          0.84              1.28
    1,056   3.47                   1.79              **0.97**          1.30
    2,000   3.87                   3.33              **1.63**          **1.62**
    4,000   4.70                   -                 3.27              **2.69**
    20,000  **13.3** (2 x 32: 17.3)
    ======  =====================  ================  ================  ====================
    """
    sms = max(sm_count, 1)
    alone = pop <= SCHEDULERS_PER_SM * sms  # every snake can have a scheduler's warp
    if lanes is None:
        lanes = COOP_LANES if alone else 1
        fits = SCHEDULERS_PER_SM * 32 * sms  # threads: one warp per scheduler
        while not alone and lanes < SHARED_LANES and pop * lanes * 2 <= fits:
            lanes *= 2
    if lanes == 1:
        return 1, cuda_block_dim(pop, sms)
    return lanes, lanes if alone else max(lanes, 32)


#: threads per snake of a default launch where each snake has a warp of its own ...
COOP_LANES = 16
#: ... and at most this many where snakes share warps
SHARED_LANES = 8
#: warps of the kernel that fit one SM's 65,536 registers at 255 registers a thread
WARPS_PER_SM = 8


def physics_fingerprint() -> str:
    """16 hex digits of Warp's content hash of the physics kernel (its source, the functions it
    calls, its constants and compile options): two runs that record the same fingerprint were
    simulated by the same physics code, whatever the package version says."""
    return simulate_kernel(1).module.get_module_hash().hex()[:16]


def _ensure_loaded(kernel: wp.Kernel, device: str, block_dim: int | None) -> None:
    with _LOCK:
        key = (kernel.key, device, block_dim)
        if key not in _LOADED:
            wp.load_module(module=kernel.module, device=device, block_dim=block_dim)
            _LOADED.add(key)


def simulate(
    angles: np.ndarray,
    snake: SnakeConfig | None = None,
    scene: Scene | None = None,
    device: str = "cpu",
    record: Literal["com", "segments"] = "com",
    dead_joints: tuple[int, ...] | list[int] = (),
    drop_height_m: float = 0.0,
    threads: int | None = None,
    block_dim: int | None = None,
    lanes: int | None = None,
    profile: bool = False,
    audit: bool = False,
) -> Rollout:
    """Simulate a population of snakes for ``steps = angles.shape[1]`` control steps.

    angles: [pop, steps, n_joints, 2] desired joint angles (rad); [..., 0] horizontal (about the
        vertical axis), [..., 1] vertical. Non-finite values count as 0; all are clamped to
        +-snake.joint_limit_rad and held for each control step of snake.dt_control_s.
    dead_joints: joint indices (0 = next to the head) whose actuators are dead: limp, limits kept.
    drop_height_m: the straight initial pose is lifted by this much (m, >= 0) above resting on
        the ground.
    device: "cpu", "cuda:N", or "cuda:N+cpu": the GPU and the host's cores together, the host
        taking the last ``host_share`` snakes (small populations run on the host alone, where
        a snake is faster than on one GPU thread).
    threads: host threads that share the host's snakes (default os.cpu_count(); one fewer in a
        hybrid launch, whose GPU is driven from a thread of its own).
    block_dim: CUDA only, threads per block, a multiple of ``lanes`` (default ``cuda_launch``'s).
        Each value is compiled once per process and cached on disk.
    lanes: threads per snake, 1, 2, 4, 8, 16 or 32 (default: 1 on the CPU, ``cuda_launch``'s on
        a GPU; 1 where only ``block_dim`` is given). Above 1 the neighbouring threads of a warp
        share each snake (``simulate_kernel``), with the same results bit for bit; on the CPU
        that needs ``wp.config.enable_cpu_blocks`` (tests use it to check the cooperative
        kernel).
    profile: run the kernel's profiling variant, which fills ``Rollout.phase_cycles``,
        ``Rollout.solver_sweeps`` and ``Rollout.substep_sweeps`` (a benchmark aid,
        bench/phases.py; 8 bytes a snake-substep more memory; the other results are the same).
    audit: run the kernel's auditing variant, whose ``max_penetration_m``,
        ``max_joint_excess_rad`` and ``max_speed_m_s`` are the worst at the end of any substep
        instead of at the control-step samples (the tests' check; the other results are the
        same).
    Initial pose: straight along +x, head (segment 0) at +x, centre of mass at x = y = 0
    (``SnakeConfig.start_centres_m``); a scene box that overlaps it is refused with a ValueError
    that names the box (``Scene.check_start``).
    """
    snake = SnakeConfig() if snake is None else snake
    scene = Scene.flat() if scene is None else scene
    a = np.asarray(angles)
    if a.ndim != 4 or a.shape[2] != snake.n_joints or a.shape[3] != 2:
        raise ValueError(
            f"simulate: angles must have shape [pop, steps, {snake.n_joints}, 2], got {a.shape}"
        )
    pop = int(a.shape[0])
    if pop < 1 or a.shape[1] < 1:
        raise ValueError(f"simulate: need pop >= 1 and steps >= 1, got shape {a.shape}")
    if record not in ("com", "segments"):
        raise ValueError(f"simulate: record must be 'com' or 'segments', got {record!r}")
    dead = np.zeros(snake.n_joints, dtype=np.int32)
    for j in dead_joints:
        if not 0 <= int(j) < snake.n_joints:
            raise ValueError(f"simulate: dead joint {j} outside 0..{snake.n_joints - 1}")
        dead[int(j)] = 1
    drop = float(drop_height_m)
    if not (np.isfinite(drop) and drop >= 0.0):  # below 0 the spheres would start in the ground
        raise ValueError(f"simulate: drop_height_m must be a finite height >= 0 (m), got "
                         f"{drop_height_m!r}")
    whole = isinstance(threads, (int, np.integer)) and not isinstance(threads, bool)
    if threads is not None and not (whole and threads >= 1):
        raise ValueError(f"simulate: threads must be a whole number >= 1 or None, got {threads!r}")
    scene.check_start(snake, drop)
    boxes = np.asarray(scene.boxes, dtype=np.float32).reshape(-1, 2, 3)
    n_boxes = boxes.shape[0]
    # Warp arrays must not be empty-shaped in a launch; a dummy box is never looked at (n_boxes=0)
    box_pad = boxes if n_boxes else np.zeros((1, 2, 3), np.float32)
    if block_dim is not None and not 1 <= int(block_dim) <= MAX_BLOCK_DIM:
        raise ValueError(f"simulate: block_dim must be in 1..{MAX_BLOCK_DIM}, got {block_dim}")
    if lanes is not None and int(lanes) not in LANES:
        raise ValueError(f"simulate: lanes must be one of {LANES}, got {lanes}")
    if lanes is not None and block_dim is not None and int(block_dim) % int(lanes):
        raise ValueError(f"simulate: block_dim must be a multiple of lanes={lanes}, got "
                         f"{block_dim}")

    def run(part: np.ndarray, on: str, n_threads: int | None) -> Rollout:
        return _launch(part, snake, dead, box_pad, n_boxes, on, record == "segments",
                       drop, n_threads, block_dim, lanes, profile, audit)

    check_device(device)
    parts = device.split("+")
    if len(parts) == 1:
        return run(a, device, threads)
    gpus = [d for d in parts if d != "cpu"]
    if len(parts) != 2 or len(gpus) != 1 or wp.get_device(gpus[0]).is_cpu:
        raise ValueError(f"simulate: a hybrid device is 'cuda:N+cpu', got {device!r}")
    cores = threads or max((os.cpu_count() or 2) - 1, 1)
    n_host = host_share(pop, cores, wp.get_device(gpus[0]).sm_count)
    if n_host == pop:  # the GPU has nothing to do: every core for the host
        return run(a, "cpu", threads)
    return _split_launch(run, a, gpus[0], cores, n_host)


def _split_launch(run, a: np.ndarray, gpu: str, cores: int, n_host: int) -> Rollout:
    """``run(part, device, threads)`` of the first ``pop - n_host`` snakes on ``gpu`` and of the
    last ``n_host`` on ``cores`` host threads at the same time, joined in population order."""
    pop = len(a)
    if n_host == pop:
        return run(a, "cpu", cores)
    if n_host == 0:
        return run(a, gpu, None)
    # the GPU's launch, wait and copy release the GIL, so its thread runs beside the host's
    gpu_out: list = []

    def run_gpu() -> None:
        try:
            gpu_out.append(run(a[: pop - n_host], gpu, None))
        except BaseException as e:  # noqa: BLE001 (re-raised in the caller's thread below)
            gpu_out.append(e)

    gpu_thread = threading.Thread(target=run_gpu)
    gpu_thread.start()
    try:
        host = run(a[pop - n_host:], "cpu", cores)
    finally:
        gpu_thread.join()
    if isinstance(gpu_out[0], BaseException):
        raise gpu_out[0]
    return Rollout(*(None if getattr(host, f.name) is None
                     else np.concatenate([getattr(gpu_out[0], f.name), getattr(host, f.name)])
                     for f in fields(Rollout)))


def scratch_layout(snake: SnakeConfig, lanes: int, store_masked: bool = False,
                   padded: bool = False, keep_push: bool = True) -> list[tuple[int, type]]:
    """(columns per snake, Warp dtype) of each scratch array, in the kernel's argument order
    (``simulate_kernel``'s ``store_masked``: whether the masked blocks get columns;
    ``padded``: the 3x3 blocks as ``MAT34``; ``keep_push``: whether the spheres' impulses
    get columns)."""
    n, J = snake.n_segments, snake.n_joints
    Jm = J if store_masked else 0
    nk = n if keep_push else 0
    m33 = MAT34 if padded else wp.mat33
    cap = n * CONTACTS_PER_SEGMENT
    return [
        *[(n, wp.vec3), (n, wp.quat), (n, wp.vec3), (n, wp.vec3), (n, wp.vec3), (n, wp.quat)],
        (2 * n, wp.vec3), (2 * n, float), (2 * n, float), (2 * n, int),
        *[(n, m33)] * 3, (n, int), (nk, wp.spatial_vector), (nk, wp.vec3),
        (J, wp.vec3), (J, wp.vec3), (J, m33),
        *[(J, wp.spatial_matrix)] * 4, *[(Jm, wp.spatial_matrix)] * 2,
        *[(J, wp.spatial_vector)] * 6, *[(J, wp.vec2)] * 3,
        (cap, int), (cap, int), (cap, wp.vec3), (cap, float), (cap, float), (cap, float),
        (lanes, wp.vec3), (lanes, float), (lanes, wp.vec3i),
    ]


def layout_options(opts: dict[str, bool]) -> dict[str, bool]:
    """Of ``kernel_options``' choices, those that shape the scratch (``scratch_layout``'s)."""
    return {k: opts[k] for k in ("store_masked", "padded", "keep_push")}


def scratch_bytes(snake: SnakeConfig, lanes: int, store_masked: bool = False,
                  padded: bool = False, keep_push: bool = True) -> int:
    """Bytes of one snake's scratch arrays (``scratch_layout``)."""
    return sum(k * wp.types.type_size_in_bytes(t)
               for k, t in scratch_layout(snake, lanes, store_masked, padded, keep_push))


def check_wide_aligned(arrays: list[wp.array]) -> None:
    """Raise unless every 6x6 and padded 3x3 array among ``arrays`` has its data and strides
    on 16-byte words: the kernel reads them as such on a GPU (``_kernels.load66``,
    ``load33``); empty ones have none."""
    for arr in arrays:
        if arr.dtype in (wp.spatial_matrix, MAT34) and arr.size and (
                arr.ptr % 16 or any(t % 16 for t in arr.strides)):
            raise RuntimeError(f"simulate: a {arr.dtype._shape_[0]}x{arr.dtype._shape_[1]} "
                               f"scratch array at {arr.ptr:#x} with strides {arr.strides} is "
                               "not on 16-byte words")


def stores_masked_blocks(cpu: bool, lanes: int) -> bool:
    """Whether a launch on the CPU (``cpu``) or a GPU with ``lanes`` threads a snake runs the
    kernel that stores the masked blocks (``simulate_kernel``'s ``store_masked``; ``_MASKED``)."""
    if _MASKED == "auto":
        return not cpu and lanes > 1
    return _MASKED == "stored"


def kernel_options(cpu: bool, lanes: int) -> dict[str, bool | int]:
    """``simulate_kernel``'s ``store_masked``, ``padded``, ``carry_gram``, ``keep_push``,
    ``skip_unread``, ``skip_ones`` and ``prefetch`` for a launch on the CPU (``cpu``) or a GPU
    with ``lanes`` threads a snake (each choice the same bits): the masked blocks as
    ``stores_masked_blocks`` says, the 3x3 blocks padded and the Gram products not carried on
    GPUs (1.05x at 200 snakes on an H100, and fewer spills), the other way round on the CPU
    (1.4 % and 2.0 % fewer instructions); the spheres' impulses kept (1.4 % fewer
    instructions; 3-5 % more spills on a GPU), the unread Gram entries left out (3.7 %) and
    the masks' products by 1 (3.7 %) on the CPU only; the solve's loads prefetched one
    iteration ahead on GPUs at one thread a snake only (1.04x at 20,000 snakes on an H100;
    0.92x and 0.87x at 200 and 2,000, where the lanes run them: physics README,
    "Prefetching"). (The lean addresses are every launch's where its arrays allow them:
    ``lean_index``.)"""
    return {"store_masked": stores_masked_blocks(cpu, lanes), "padded": not cpu,
            "carry_gram": cpu, "keep_push": cpu, "skip_unread": cpu, "skip_ones": cpu,
            "prefetch": 1 if not cpu and lanes == 1 else 0}


def lean_index(cpu: bool, arrays: list) -> bool:
    """``simulate_kernel``'s ``lean_index`` for a launch on the CPU (``cpu``) or a GPU with
    these arguments: the CPU's lean addresses are 64-bit; a CUDA build's are 32-bit
    (``_kernels.INDEXING_CUDA``), so every element of each two-index array among ``arrays``
    must start less than ``OFFSET32_LIMIT`` bytes (4 GiB) from the array's data, else it
    takes Warp's indexing (the same bits); other arguments are not looked at."""
    return cpu or all(
        sum((n - 1) * abs(t) for n, t in zip(arr.shape, arr.strides)) < OFFSET32_LIMIT
        for arr in arrays if isinstance(arr, wp.array) and arr.ndim == 2 and arr.size)


def _launch(a: np.ndarray, snake: SnakeConfig, dead: np.ndarray, box_pad: np.ndarray,
            n_boxes: int, device: str, rec: bool, drop_height_m: float, threads: int | None,
            block_dim: int | None, lanes: int | None, profile: bool = False,
            audit: bool = False) -> Rollout:
    """One launch of the whole of ``a`` on one Warp device (CPU: split over host threads)."""
    pop, steps = int(a.shape[0]), int(a.shape[1])
    dev = wp.get_device(device)
    device = str(dev)
    if dev.is_cpu:
        lanes = lanes or 1
        if lanes > 1 and not wp.config.enable_cpu_blocks:
            raise ValueError("simulate: lanes > 1 on the CPU needs "
                             "wp.config.enable_cpu_blocks = True")
        # with lanes a block is one snake; without, a CPU launch runs its threads one after
        # another and there is no block size to choose
        block_dim = lanes if lanes > 1 else None
    elif block_dim is None:
        lanes, block_dim = cuda_launch(pop, dev.sm_count, lanes)
    else:
        lanes = lanes or 1
    opts = kernel_options(dev.is_cpu, lanes)
    n = snake.n_segments

    def z(shape, dtype):
        return wp.zeros(shape, dtype=dtype, device=device)

    # Scratch rows are per snake ([pop, k]). On a GPU neighbouring threads are neighbouring
    # snakes, so the arrays are stored [k, pop] and viewed transposed: a warp's loads coalesce
    # (faster from 16 snakes per block on, within 2 % below). A CPU thread walks one snake and
    # wants that snake's row contiguous.
    if _LAYOUT == "auto":
        coalesce = not dev.is_cpu and lanes == 1  # the lanes of a block share one snake's rows
    else:
        coalesce = _LAYOUT == "interleaved"

    def scratch_array(shape, dtype):
        if coalesce:
            return wp.zeros((shape[1], shape[0]), dtype=dtype, device=device).transpose()
        return z(shape, dtype)

    J = snake.n_joints
    blocks = layout_options(opts)
    layout = scratch_layout(snake, lanes, **blocks)
    prof_cols = len(PHASES) + 2 + steps * snake.substeps  # int64 counters of the profiled kernel
    per_snake = scratch_bytes(snake, lanes, **blocks) + steps * J * 2 * 4 + (
        (steps + 1) * (12 * (n if rec else 0) + 12 + 4) + 20) + (8 * prof_cols if profile else 0)
    _check_fits(pop, per_snake, device)
    a = np.ascontiguousarray(a, dtype=np.float32)
    d_angles = wp.array(a, dtype=float, device=device)
    d_dead = wp.array(dead, dtype=int, device=device)
    d_lo = wp.array(np.ascontiguousarray(box_pad[:, 0]), dtype=wp.vec3, device=device)
    d_hi = wp.array(np.ascontiguousarray(box_pad[:, 1]), dtype=wp.vec3, device=device)
    scratch = [scratch_array((pop, k), t) for k, t in layout]
    check_wide_aligned(scratch)
    d_com = z((pop, steps + 1), wp.vec3)
    d_segs = z((pop, steps + 1, n) if rec else (1, 1, 1), wp.vec3)
    d_energy = z((pop, steps + 1), float)
    d_pen = z(pop, float)
    d_exc = z(pop, float)
    d_speed = z(pop, float)
    d_torque = z((pop, 2), float)
    d_prof = wp.zeros((pop, prof_cols) if profile else (1, 1), dtype=wp.int64, device=device)

    def args(offset: int) -> list:
        return [
            d_angles,
            d_dead,
            d_lo,
            d_hi,
            n_boxes,
            n,
            steps,
            snake.substeps,
            snake.solver_sweeps,
            snake.radius_m,
            snake.mass_kg,
            snake.joint_limit_rad,
            snake.max_torque_nm,
            snake.servo_gain_per_s,
            snake.friction_static,
            snake.friction_dynamic,
            snake.self_mu_s,
            snake.self_mu_d,
            snake.self_mu_s if snake.self_static_friction else 0.0,
            snake.restitution,
            snake.rolling_resistance_m,
            snake.gravity_m_s2,
            snake.dt_control_s,
            float(drop_height_m),
            int(rec),
            offset,
            *scratch,
            d_com,
            d_segs,
            d_energy,
            d_pen,
            d_exc,
            d_speed,
            d_torque,
            d_prof,
        ]

    kernel = simulate_kernel(lanes, profile, snake.fast_math and not dev.is_cpu, audit,
                             lean_index=lean_index(dev.is_cpu, args(0)), **opts)
    _ensure_loaded(kernel, device, block_dim)
    if dev.is_cpu:
        # Warp's CPU blocks keep their shared memory in a process-wide slot: one thread at a time
        n_threads = 1 if lanes > 1 else max(1, min(pop, threads or os.cpu_count() or 1))
        bounds = np.linspace(0, pop, n_threads + 1).astype(int)
        cmds = [
            wp.launch(
                kernel,
                dim=(int(hi - lo), lanes),
                block_dim=block_dim or 1,
                inputs=args(int(lo)),
                device=device,
                record_cmd=True,
            )
            for lo, hi in itertools.pairwise(bounds)
            if hi > lo
        ]
        if len(cmds) == 1:
            cmds[0].launch()
        else:
            # the compiled CPU kernel is called through ctypes, which releases the GIL
            workers = [threading.Thread(target=c.launch) for c in cmds]
            for t in workers:
                t.start()
            for t in workers:
                t.join()
    else:
        wp.launch(kernel, dim=(pop, lanes), inputs=args(0), device=device, block_dim=block_dim)
        wp.synchronize_device(device)

    torque = d_torque.numpy().astype(np.float32)
    prof = d_prof.numpy() if profile else None
    return Rollout(
        com=d_com.numpy().reshape(pop, steps + 1, 3).astype(np.float32),
        segments=d_segs.numpy().reshape(pop, steps + 1, n, 3).astype(np.float32) if rec else None,
        energy_j=d_energy.numpy().astype(np.float32),
        max_penetration_m=d_pen.numpy().astype(np.float32),
        max_joint_excess_rad=d_exc.numpy().astype(np.float32),
        max_speed_m_s=d_speed.numpy().astype(np.float32),
        max_torque_ratio=torque[:, 0].copy(),
        over_torque_share=torque[:, 1].copy(),
        phase_cycles=None if prof is None else prof[:, :len(PHASES)],
        solver_sweeps=None if prof is None else prof[:, len(PHASES):len(PHASES) + 2],
        substep_sweeps=None if prof is None else prof[:, len(PHASES) + 2:],
    )
