"""Batch fitness of genotypes: phenotypes -> angle table -> one simulator launch -> fitness."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from snakewarp.controller import angle_table
from snakewarp.damage import evenly_spread
from snakewarp.fitness import fitness, self_contact_share
from snakewarp.physics import Rollout, simulate
from snakewarp.scene import Scene
from snakewarp.snake import SnakeConfig

if TYPE_CHECKING:
    from snakewarp.config import EvolveConfig


#: No sphere of the default robot legitimately moves this fast (the physics tests see at most
#: ~5 m/s under bang-bang tables); a trial that does was driven into numerical instability and
#: scores 0, so that evolution cannot exploit the solver.
MAX_PLAUSIBLE_SPEED_M_S = 20.0


def plausible(rollout: Rollout) -> np.ndarray:
    """bool [pop]: trials whose track is finite and whose spheres stayed below the speed bound."""
    finite = np.isfinite(rollout.com).all(axis=(1, 2))
    return finite & (np.nan_to_num(rollout.max_speed_m_s, nan=np.inf) <= MAX_PLAUSIBLE_SPEED_M_S)


def trial_keys(trials: np.ndarray) -> list[bytes]:
    """A 128-bit BLAKE2 digest of each trial of ``trials`` [n, ...]: equal keys, byte-for-byte
    equal trials, and so the same simulation (0.0 and -0.0 differ)."""
    rows = np.ascontiguousarray(trials).reshape(len(trials), -1)
    return [hashlib.blake2b(row, digest_size=16).digest() for row in rows]


def distinct_trials(trials: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(indices [k] of the first of each distinct trial of ``trials`` [n, ...], in order;
    inverse [n], which of those k each trial is: ``trials[first][inverse]`` is ``trials``),
    distinct as ``trial_keys`` tells."""
    seen: dict[bytes, int] = {}
    first: list[int] = []
    inverse = np.empty(len(trials), np.int64)
    for i, key in enumerate(trial_keys(trials)):
        k = seen.setdefault(key, len(first))
        if k == len(first):
            first.append(i)
        inverse[i] = k
    return np.array(first, np.int64), inverse


#: most trials a ``SnakeEvaluator`` remembers the outcome of (the oldest are forgotten first;
#: about 150 bytes each, 40 MB in all)
MEMO_TRIALS = 1 << 18


class SnakeEvaluator:
    """Evaluates whole populations of snake phenotypes in one ``simulate`` call."""

    def __init__(self, snake: SnakeConfig, scene: str | Scene = "flat", scene_seed: int = 0,
                 fitness_kind: str = "any", damage: int = 0, device: str = "cpu",
                 replicas: int = 1, noise_rad: float = 1e-3, resample: bool = False,
                 audit: bool = False, self_contact_max: float = 1.0,
                 substeps_also: Sequence[int] = ()):
        self.snake = snake
        #: the physics substep counts every trial is simulated at, the robot's own first
        #: (``EvolveConfig.fitness_substeps``); its fitness is the mean over them
        self.substep_counts = (snake.substeps,
                               *(int(n) for n in substeps_also if n != snake.substeps))
        self.scene = scene if isinstance(scene, Scene) else Scene.by_name(scene, snake, scene_seed)
        self.fitness_kind = fitness_kind
        self.dead_joints = evenly_spread(damage, snake.n_joints) if damage else ()
        self.device = device
        #: trials per genotype (``EvolveConfig.fitness_replicas``) and their perturbation (rad)
        self.replicas = replicas
        self.noise_rad = noise_rad
        #: perturbations drawn anew for each generation (``EvolveConfig.fitness_resample``)
        self.resample = resample
        #: diagnostics at every substep (``simulate(..., audit=True)``) instead of the samples
        self.audit = audit
        #: a trial that touches itself at more than this share of its control steps scores 0
        #: (``EvolveConfig.fitness_self_contact_max``; 1: any may)
        self.self_contact_max = self_contact_max
        #: trial simulations (one a trial and substep count) scored 0 because the simulation
        #: became implausible (see ``plausible``)
        self.implausible = 0
        #: trials simulated by ``fitness_of_trials``: those it had not simulated before
        self.simulated = 0
        #: ``trial_keys`` key -> (fitness, plausible) of the trials simulated so far (not on a
        #: hybrid "cuda:N+cpu" device, where which device takes a trial depends on its batch)
        self._memo: dict[bytes, tuple[float, bool]] = {}

    @classmethod
    def from_config(cls, cfg: EvolveConfig) -> SnakeEvaluator:
        """The evaluator of a run's settings (robot, scene, fitness, damage, device)."""
        scene = cfg.scene
        if cfg.scene_boxes:  # a custom scene
            scene = cfg.custom_scene()
        return cls(cfg.snake, scene, cfg.scene_seed, cfg.fitness, cfg.damage, cfg.device,
                   cfg.fitness_replicas, cfg.fitness_noise_rad, cfg.fitness_resample,
                   self_contact_max=cfg.fitness_self_contact_max,
                   substeps_also=cfg.fitness_substeps)

    def rollout(self, phenotypes: Sequence[str], record: str = "com") -> Rollout:
        """Simulate the trial of every phenotype; see ``snakewarp.simulate``."""
        return self._simulate(angle_table(phenotypes, self.snake), record)

    def _simulate(self, angles: np.ndarray, record: str = "com",
                  substeps: int | None = None) -> Rollout:
        """One launch of angle tables [trials, steps, joints, 2] in this evaluator's setting
        (the segments recorded too where the fitness needs them), at the robot's own physics
        substeps or at ``substeps``."""
        if self.self_contact_max < 1.0:
            record = "segments"
        snake = self.snake if substeps in (None, self.snake.substeps) \
            else self.snake.model_copy(update={"substeps": substeps})
        return simulate(angles, snake=snake, scene=self.scene, device=self.device,
                        record=record, dead_joints=self.dead_joints, audit=self.audit)

    def perturbations(self, generation: int = 0) -> np.ndarray:
        """float32 [replicas, steps, joints, 2] added to each genotype's desired angles (rad):
        none for replica 0, Gaussian of ``noise_rad`` for the others, from seed 0 (with
        ``resample``: from the seed (0, generation))."""
        s = self.snake
        rng = np.random.default_rng((0, generation) if self.resample else 0)
        noise = rng.normal(0.0, self.noise_rad,
                           (self.replicas, s.n_steps, s.n_joints, 2)).astype(np.float32)
        noise[0] = 0.0
        return noise

    def __call__(self, phenotypes: Sequence[str],
                 generations: Sequence[int] | None = None) -> np.ndarray:
        """Fitness float64 [len(phenotypes)]; 100 = twice the body length in the trial (the
        mean over ``replicas`` perturbed trials, all of them in one launch). ``generations``
        [len(phenotypes)]: the generation each phenotype is evaluated for (default 0), which
        picks its perturbations when they are resampled."""
        if len(phenotypes) == 0:
            return np.zeros(0)
        return self.fitness_of_trials(self.trials(phenotypes, generations))

    def trials(self, phenotypes: Sequence[str],
               generations: Sequence[int] | None = None) -> np.ndarray:
        """float32 [len(phenotypes) * replicas, steps, joints, 2]: each phenotype's angle table
        with its ``replicas`` perturbations (phenotype-major), as ``fitness_of_trials`` takes
        them; see ``__call__``."""
        angles = angle_table(phenotypes, self.snake)
        if self.replicas == 1:
            return angles
        gens = [0] * len(phenotypes) if generations is None or not self.resample \
            else [int(g) for g in generations]
        noise = {g: self.perturbations(g) for g in sorted(set(gens))}
        trials = angles[:, None] + np.stack([noise[g] for g in gens])
        return trials.reshape(-1, *angles.shape[1:])

    def fitness_of_trials(self, trials: np.ndarray) -> np.ndarray:
        """Fitness float64 [len(trials) // replicas] of ``trials`` (from ``trials``, possibly
        of several batches one after the other), in one launch of the distinct ones that this
        evaluator has not simulated before: genotypes whose tables are the same (many random
        ones clamp to one constant pose, and generations bring back tables of earlier ones)
        are simulated once. The same fitness as simulating every trial, since a snake's trial
        does not depend on the others in its launch; on a hybrid "cuda:N+cpu" device, where
        which device takes a trial does, only the duplicates within one call are. With several
        ``substep_counts`` each trial's fitness is the mean over them (one launch each)."""
        if len(trials) == 0:
            return np.zeros(0)
        memo = self._memo if "+" not in self.device else {}
        fit = np.zeros(len(trials))
        plain = trial_keys(trials)
        for n in self.substep_counts:
            # the robot's own count keeps the plain key, so a single count is as before
            tag = b"" if n == self.snake.substeps else f"@{n}".encode()
            keys = [key + tag for key in plain]
            new: dict[bytes, int] = {}
            for i, key in enumerate(keys):
                if key not in memo:
                    new.setdefault(key, i)
            if new:
                got, ok = self._outcome(self._simulate(
                    trials[np.fromiter(new.values(), np.int64, len(new))], substeps=n))
                memo.update(zip(new, zip(got.tolist(), ok.tolist())))
                self.simulated += len(new)
            out = [memo[key] for key in keys]
            self.implausible += sum(not good for _, good in out)
            fit += np.array([f for f, _ in out], np.float64)
        while len(memo) > MEMO_TRIALS:
            del memo[next(iter(memo))]
        fit /= len(self.substep_counts)
        return fit.reshape(-1, self.replicas).mean(axis=1)

    def score(self, roll: Rollout) -> np.ndarray:
        """Fitness float64 [pop] of simulated trials; implausible ones score 0."""
        fit, ok = self._outcome(roll)
        self.implausible += int((~ok).sum())
        return fit

    def _outcome(self, roll: Rollout) -> tuple[np.ndarray, np.ndarray]:
        """(fitness float64 [pop], 0 where implausible or touching itself more than
        ``self_contact_max`` allows; plausible bool [pop]) of ``roll``."""
        ok = plausible(roll)
        score = ok.copy()
        if self.self_contact_max < 1.0:
            score &= self_contact_share(roll.segments, self.snake.radius_m) <= self.self_contact_max
        return np.where(score, fitness(roll.com, self.snake, self.fitness_kind), 0.0), ok
