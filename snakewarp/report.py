"""Report of an experiment: the paper's panels, Koza's statistics beside the paper's numbers, CSV.

Input is an experiment directory as the runner writes it (``docs``/contracts: Experiment
directory layout)::

    EXP_DIR/experiment.json
    EXP_DIR/runs/<variant>-<k>/stats.jsonl   (+ done, best.xml, replay/*.png)

or, for an experiment of several conditions (e.g. damage of 1, 2, 4, 8 segments), one such
directory per condition: ``EXP_DIR/<condition>/experiment.json`` and ``.../runs/``; an optional
``EXP_DIR/experiment.json`` then names the whole. Runs without ``done`` are still running: they
count only for the generations they have reached (see ``lpcsg.stats``), so a report of a
running experiment is a provisional one.

``write_report`` writes into ``OUT_DIR`` (default ``EXP_DIR/report``)::

    report.md | report.html      the report (HTML embeds every image, so it is one file)
    figures/*.png                panels (a), (b), (c) per condition; Fd/Fh for damage
    replay/<condition>/<run>/*.png   copies of the runs' replay images
    csv/per_generation.csv       P(M, i), Wilson band, I(M, i, z), mean best, Fd/Fh by generation
    csv/runs.csv                 every run's per-generation record
    csv/summary.csv              one row per condition and variant
    csv/comparison.csv           our numbers beside the paper's
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import re
import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from lpcsg import stats
from snakewarp.paper_values import PAPER_NOTES, PaperValue, paper_values, preset_for

if TYPE_CHECKING:
    from snakewarp.replay import Genotype

#: Confidence levels z of the computational effort I(M, i, z) (the paper uses 0.9).
EFFORT_Z = (0.9, 0.99)
#: Coverage of the Wilson band and of the bootstrap interval.
CONFIDENCE = 0.95
_COLOURS = {"lms": "tab:blue", "canonical": "tab:orange"}
_LABELS = {"lms": "GP with LMS", "canonical": "canonical GP"}


class ExperimentFormatError(ValueError):
    """An experiment directory that does not follow the layout; the message names the file."""


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


@dataclass
class RunRecord:
    """One run's records: per-generation arrays [generations] and whether it has finished."""

    name: str
    variant: str
    index: int
    path: Path
    best: np.ndarray
    mean: np.ndarray
    evaluations: np.ndarray
    done: bool
    replays: list[Path] = field(default_factory=list)


@dataclass
class Condition:
    """One experiment.json with its runs; ``name`` is "" for a single-condition experiment."""

    name: str
    path: Path
    meta: dict
    runs: list[RunRecord]

    def require(self, key: str) -> object:
        """A required field of experiment.json."""
        if key not in self.meta:
            raise ExperimentFormatError(f"{self.path / 'experiment.json'}: missing field {key!r}")
        return self.meta[key]

    @property
    def target(self) -> float:
        return float(self.require("target_fitness"))  # type: ignore[arg-type]

    @property
    def population_size(self) -> int:
        return int(self.require("population_size"))  # type: ignore[call-overload]

    @property
    def variants(self) -> list[str]:
        # LMS first, canonical second: the paper's panels (a) and (b).
        listed = [str(v) for v in self.meta.get("variants", [])]
        found = {r.variant for r in self.runs}
        order = ["lms", "canonical"] + listed + sorted(found)
        return [v for i, v in enumerate(order) if v in found and v not in order[:i]]

    @property
    def damaged_segments(self) -> int:
        """Number of dead joints from the ``damage`` field (int, or a list of joints)."""
        d = self.meta.get("damage") or 0
        if isinstance(d, (list, tuple)):
            return len(d)
        if isinstance(d, dict):
            d = d.get("n_dead", d.get("segments", 0))
        try:
            return int(d)  # type: ignore[call-overload]
        except (TypeError, ValueError):
            raise ExperimentFormatError(
                f"{self.path / 'experiment.json'}: field 'damage' is {d!r}, expected a number "
                "of damaged segments"
            ) from None

    @property
    def healthy_best_fitness(self) -> float | None:
        v = self.meta.get("healthy_best_fitness")
        return None if v is None else float(v)

    @property
    def label(self) -> str:
        if self.damaged_segments:
            n = self.damaged_segments
            what = f"damage to {n} segment{'s' if n != 1 else ''}"
            return f"{self.name}: {what}" if self.name else what
        return self.name


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ExperimentFormatError(f"{path}:{e.lineno}: not valid JSON ({e.msg})") from None
    except OSError as e:
        raise ExperimentFormatError(f"{path}: cannot read ({e.strerror})") from None
    if not isinstance(data, dict):
        raise ExperimentFormatError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_stats(path: Path) -> list[dict]:
    """The per-generation records of one stats.jsonl, checked to be generations 0, 1, 2, ..."""
    records: list[dict] = []
    if not path.exists():
        return records
    for lineno, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as e:
            raise ExperimentFormatError(f"{path}:{lineno}: not valid JSON ({e.msg})") from None
        for key in ("generation", "best"):
            if key not in rec:
                raise ExperimentFormatError(f"{path}:{lineno}: missing field {key!r}")
        if rec["generation"] != len(records):
            raise ExperimentFormatError(
                f"{path}:{lineno}: field 'generation' is {rec['generation']}, "
                f"expected {len(records)}"
            )
        records.append(rec)
    return records


def _natural_key(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def _read_runs(cond_dir: Path) -> list[RunRecord]:
    runs_dir = cond_dir / "runs"
    runs: list[RunRecord] = []
    if not runs_dir.is_dir():
        return runs
    dirs = sorted((p for p in runs_dir.iterdir() if p.is_dir()), key=lambda p: _natural_key(p.name))
    for d in dirs:
        variant, sep, k = d.name.rpartition("-")
        if not sep or not k.isdigit() or not variant:
            raise ExperimentFormatError(f"{d}: run directory name must be <variant>-<k>")
        recs = read_stats(d / "stats.jsonl")
        best = np.array([float(r["best"]) for r in recs])
        mean = np.array([float(r.get("mean", math.nan)) for r in recs])
        evals = np.array([float(r.get("evaluations", math.nan)) for r in recs])
        replays = sorted((d / "replay").glob("*.png")) if (d / "replay").is_dir() else []
        runs.append(
            RunRecord(d.name, variant, int(k), d, best, mean, evals, (d / "done").exists(), replays)
        )
    return runs


def load_experiment(exp_dir: str | Path) -> tuple[dict, list[Condition]]:
    """``(top-level experiment.json or {}, conditions)``; detects the optional conditions level."""
    exp_dir = Path(exp_dir)
    if not exp_dir.is_dir():
        raise ExperimentFormatError(f"{exp_dir}: no such experiment directory")
    top = exp_dir / "experiment.json"
    if (exp_dir / "runs").is_dir():
        if not top.exists():
            raise ExperimentFormatError(f"{top}: missing (the directory has runs/)")
        meta = _read_json(top)
        return meta, [Condition("", exp_dir, meta, _read_runs(exp_dir))]
    meta = _read_json(top) if top.exists() else {}
    found = {p.name for p in exp_dir.iterdir() if p.is_dir() and (p / "experiment.json").exists()}
    if not found:
        raise ExperimentFormatError(
            f"{exp_dir}: neither runs/ nor condition folders with experiment.json"
        )
    # In the order experiment.json lists them, then any others in natural order.
    listed = [str(c) for c in meta.get("conditions", []) if str(c) in found]
    names = listed + sorted(found - set(listed), key=_natural_key)
    conditions = [
        Condition(n, d, _read_json(d / "experiment.json"), _read_runs(d))
        for n, d in ((n, exp_dir / n) for n in names)
    ]
    return meta, conditions


# --------------------------------------------------------------------------------------------
# Statistics
# --------------------------------------------------------------------------------------------


@dataclass
class Effort:
    """Minimum of I(M, i, z), individuals, the generation attaining it, a bootstrap interval."""

    z: float
    curve: np.ndarray  # [generations] I(M, i, z)
    minimum: float
    i_star: int | None
    boot_low: float
    boot_high: float
    boot_samples: np.ndarray  # [n_boot] I_min of each resample of the runs


@dataclass
class VariantStats:
    """Every number of one variant in one condition; arrays are [generations]."""

    variant: str
    runs: list[RunRecord]
    successes: np.ndarray
    counted: np.ndarray
    P: np.ndarray
    wilson_low: np.ndarray
    wilson_high: np.ndarray
    effort: dict[float, Effort]
    mean_best: np.ndarray
    mean_evaluations: float
    n_success: int
    recovery: np.ndarray | None  # mean over runs of Fd / Fh, damage conditions only

    @property
    def n_done(self) -> int:
        return sum(r.done for r in self.runs)

    @property
    def final_rate(self) -> tuple[int, int, float, float]:
        """``(successes, runs counted, Wilson low, Wilson high)`` at the last generation."""
        if self.P.size == 0:
            return 0, 0, math.nan, math.nan
        return (
            int(self.successes[-1]),
            int(self.counted[-1]),
            float(self.wilson_low[-1]),
            float(self.wilson_high[-1]),
        )


@dataclass
class ConditionStats:
    condition: Condition
    n_generations: int
    variants: dict[str, VariantStats]


def analyze_condition(cond: Condition, n_boot: int, rng: np.random.Generator) -> ConditionStats:
    """Koza's statistics for every variant of one condition, over a common generation axis."""
    n_gen = max((r.best.size for r in cond.runs), default=0)
    target, m = cond.target, cond.population_size
    fh = cond.healthy_best_fitness
    out: dict[str, VariantStats] = {}
    for variant in cond.variants:
        runs = [r for r in cond.runs if r.variant == variant]
        curves = [r.best for r in runs]
        finished = [r.done for r in runs]
        s, n = stats.success_counts(curves, target, n_gen, finished)
        p = stats.probability_of_success(curves, target, n_gen, finished)
        lo, hi = stats.wilson_interval(s, n, CONFIDENCE)
        effort = {}
        for z in EFFORT_Z:
            i_min, i_star = stats.minimum_effort(p, m, z)
            samples = stats.bootstrap_minimum_effort(
                curves, target, m, z, n_boot, rng=rng, n_generations=n_gen, finished=finished
            ) if runs else np.full(n_boot, np.inf)
            b_lo, b_hi = stats.percentile_interval(samples, CONFIDENCE)
            effort[z] = Effort(
                z, stats.computational_effort(p, m, z), i_min, i_star, b_lo, b_hi, samples
            )
        padded = stats.carry_forward(curves, n_gen, finished)
        mean_best = _nanmean_rows(padded)
        mean_ev, n_succ = stats.mean_evaluations_to_success(
            [r.evaluations for r in runs], curves, target
        )
        recovery = _nanmean_rows(padded / fh) if (cond.damaged_segments and fh) else None
        out[variant] = VariantStats(
            variant, runs, s, n, p, lo, hi, effort, mean_best, mean_ev, n_succ, recovery
        )
    return ConditionStats(cond, n_gen, out)


def _nanmean_rows(a: np.ndarray) -> np.ndarray:
    """Mean over runs (axis 0) ignoring NaN; NaN where no run has a value."""
    count = np.sum(np.isfinite(a), axis=0)
    total = np.nansum(np.where(np.isfinite(a), a, np.nan), axis=0)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


# --------------------------------------------------------------------------------------------
# Our numbers beside the paper's
# --------------------------------------------------------------------------------------------


@dataclass
class Comparison:
    """One row of the numbers table: our value (and its text) beside the paper's, if any."""

    quantity: str
    variant: str | None
    description: str
    ours: float
    ours_text: str
    paper: PaperValue | None

    @property
    def paper_text(self) -> str:
        if self.paper is None:
            return "—"
        v = self.paper.value
        text = f"{100 * v:g}%" if self.quantity == "final_recovery" else f"{v:g}"
        return ("≈ " if self.paper.approx else "") + text


def _format_value(quantity: str, value: float) -> str:
    """Our value of ``quantity`` as the table shows it."""
    if math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "∞"
    if quantity == "final_recovery":
        return f"{100 * value:.0f}%"
    if quantity == "recovery_generation":
        return f"{value:.0f}"
    if quantity == "effort_generations":
        return f"{value:.1f}"
    return f"{value:.2f}"


def _fmt_int(x: float) -> str:
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "∞"
    return f"{x:,.0f}"


def comparisons(cs: ConditionStats, experiment_name: str) -> list[Comparison]:
    """Rows of the numbers table for one condition, the paper's value matched by quantity."""
    cond = cs.condition
    published = paper_values(experiment_name, cond.damaged_segments or None)
    m = cond.population_size

    def paper(quantity: str, variant: str | None) -> PaperValue | None:
        for v in published:
            if v.quantity == quantity and v.variant == variant:
                return v
        return None

    rows: list[Comparison] = []
    for variant, vs in cs.variants.items():
        e = vs.effort[0.9]
        gens = e.minimum / m
        text = _format_value("effort_generations", gens)
        if e.i_star is not None:
            text += f" (i* = {e.i_star}; bootstrap {CONFIDENCE:.0%}: "
            text += f"{_format_value('effort_generations', e.boot_low / m)}–"
            text += f"{_format_value('effort_generations', e.boot_high / m)})"
        else:
            text += " (no success)"
        rows.append(Comparison(
            "effort_generations", variant,
            f"minimum effort I(M, i, 0.9) / M, generations — {_LABELS.get(variant, variant)}",
            gens, text, paper("effort_generations", variant),
        ))
    for variant, vs in cs.variants.items():
        k, n, lo, hi = vs.final_rate
        p_final = k / n if n else math.nan
        text = f"{_format_value('final_success_probability', p_final)} ({k}/{n}"
        text += f"; Wilson {CONFIDENCE:.0%}: {lo:.2f}–{hi:.2f})" if n else ")"
        rows.append(Comparison(
            "final_success_probability", variant,
            f"P(M, i) at the last generation — {_LABELS.get(variant, variant)}",
            p_final, text, paper("final_success_probability", variant),
        ))
    if "lms" in cs.variants and "canonical" in cs.variants:
        lms, can = cs.variants["lms"], cs.variants["canonical"]
        ratio = stats.effort_ratio(can.effort[0.9].minimum, lms.effort[0.9].minimum)
        # Independent resamples of each variant's runs, paired index by index.
        low, high = stats.percentile_interval(
            stats.effort_ratios(can.effort[0.9].boot_samples, lms.effort[0.9].boot_samples),
            CONFIDENCE,
        )
        text = _format_value("effort_speedup", ratio)
        if not math.isnan(ratio):
            text += f" (bootstrap {CONFIDENCE:.0%}: {_format_value('effort_speedup', low)}–"
            text += f"{_format_value('effort_speedup', high)})"
        rows.append(Comparison(
            "effort_speedup", None,
            "effort ratio canonical / LMS at z = 0.9 (> 1: LMS needs less)",
            ratio, text, paper("effort_speedup", None),
        ))
        cr, level, i_c, i_l = stats.convergence_ratio(can.mean_best, lms.mean_best)
        text = _format_value("convergence_speedup", cr)
        if i_c is not None:
            text += f" (mean best fitness {level:.1f} at generation {i_c} vs {i_l})"
        rows.append(Comparison(
            "convergence_speedup", None,
            "convergence speed-up: generations canonical / LMS to reach the level both reach",
            cr, text, paper("convergence_speedup", None),
        ))
    for variant, vs in cs.variants.items():
        if vs.recovery is None:
            continue
        g = stats.first_generation_reaching(vs.recovery, 1.0)
        text = str(g) if g is not None else f"not reached (max {100 * np.nanmax(vs.recovery):.0f}%)"
        rows.append(Comparison(
            "recovery_generation", variant,
            f"first generation with mean Fd/Fh ≥ 1 — {_LABELS.get(variant, variant)}",
            math.nan if g is None else float(g), text, paper("recovery_generation", variant),
        ))
        reached = vs.recovery[np.isfinite(vs.recovery)]
        final = float(reached[-1]) if reached.size else math.nan
        rows.append(Comparison(
            "final_recovery", variant,
            f"mean Fd/Fh at the last generation — {_LABELS.get(variant, variant)}",
            final, _format_value("final_recovery", final), paper("final_recovery", variant),
        ))
    return rows


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _save(fig: Figure, path: Path) -> Path:
    for ax in fig.axes:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def _convergence_figure(
    cs: ConditionStats, variant: str, ylim: tuple[float, float], path: Path, title: str
) -> Path:
    vs = cs.variants[variant]
    fig = Figure(figsize=(5.0, 3.6))
    ax = fig.add_subplot()
    for r in vs.runs:
        ax.plot(np.arange(r.best.size), r.best, lw=1.0, ls="-" if r.done else "--",
                label=f"run {r.index}")
    ax.axhline(cs.condition.target, color="k", lw=0.8, ls=":", label="target")
    ax.set(xlabel="generation", ylabel="best fitness", title=title, ylim=ylim)
    ax.set_xlim(0, max(cs.n_generations - 1, 1))
    ax.grid(alpha=0.3)
    if len(vs.runs) <= 12:
        ax.legend(fontsize=6, ncol=2, loc="lower right")
    return _save(fig, path)


def _success_figure(cs: ConditionStats, path: Path, title: str) -> Path:
    fig = Figure(figsize=(6.0, 3.8))
    ax = fig.add_subplot()
    ax2 = ax.twinx()
    gens = np.arange(cs.n_generations)
    for variant, vs in cs.variants.items():
        colour = _COLOURS.get(variant)
        label = _LABELS.get(variant, variant)
        ax.step(gens, vs.P, where="post", color=colour, lw=1.8, label=f"P(M,i) {label}")
        ax.fill_between(gens, vs.wilson_low, vs.wilson_high, step="post", color=colour, alpha=0.15)
        for z, ls in zip(EFFORT_Z, ("-", ":")):
            e = vs.effort[z]
            curve = np.where(np.isfinite(e.curve), e.curve, np.nan)
            ax2.plot(gens, curve, color=colour, ls=ls, lw=1.0, label=f"I(M,i,{z}) {label}")
            if e.i_star is not None:
                ax2.plot([e.i_star], [e.minimum], marker="o", color=colour, ms=5)
                ax2.annotate(f"{e.minimum:,.0f}", (e.i_star, e.minimum), fontsize=6,
                             xytext=(3, 3), textcoords="offset points", color=colour)
    ax.set(xlabel="generation", ylabel="probability of success", ylim=(0, 1.02), title=title)
    ax.set_xlim(0, max(cs.n_generations - 1, 1))
    ax2.set_ylabel("computational effort I(M, i, z), individuals")
    ax.grid(alpha=0.3)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=6, ncol=2, loc="upper center",
              bbox_to_anchor=(0.5, -0.16))
    return _save(fig, path)


def _recovery_figure(cs: ConditionStats, path: Path, title: str) -> Path:
    fig = Figure(figsize=(5.0, 3.6))
    ax = fig.add_subplot()
    fh = cs.condition.healthy_best_fitness
    for variant, vs in cs.variants.items():
        colour = _COLOURS.get(variant)
        padded = stats.carry_forward(
            [r.best for r in vs.runs], cs.n_generations, [r.done for r in vs.runs]
        )
        for row in padded:
            ax.plot(row / fh, color=colour, lw=0.5, alpha=0.35)
        ax.plot(vs.recovery, color=colour, lw=2.0, label=f"{_LABELS.get(variant, variant)} (mean)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set(xlabel="generation", ylabel="Fd / Fh", title=title)
    ax.set_xlim(0, max(cs.n_generations - 1, 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# A small document model rendered to Markdown or HTML
# --------------------------------------------------------------------------------------------


def _md_row(cells: list[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


@dataclass
class _Doc:
    blocks: list[tuple] = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def quote(self, text: str) -> None:
        self.blocks.append(("quote", text))

    def items(self, items: list[str]) -> None:
        self.blocks.append(("list", items))

    def table(self, header: list[str], rows: list[list[str]]) -> None:
        self.blocks.append(("table", header, rows))

    def images(self, paths: list[Path], captions: list[str]) -> None:
        self.blocks.append(("img", paths, captions))

    def links(self, paths: list[Path]) -> None:
        self.blocks.append(("links", paths))

    def markdown(self, base: Path) -> str:
        out: list[str] = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out.append("#" * b[1] + " " + b[2])
            elif kind == "p":
                out.append(b[1])
            elif kind == "quote":
                out.append("> " + b[1])
            elif kind == "list":
                out.append("\n".join(f"- {i}" for i in b[1]))
            elif kind == "table":
                lines = [_md_row(b[1]), "|" + "---|" * len(b[1])] + [_md_row(r) for r in b[2]]
                out.append("\n".join(lines))
            elif kind == "img":
                out.append("\n".join(
                    f"![{c}]({p.relative_to(base).as_posix()})" for p, c in zip(b[1], b[2])
                ))
            elif kind == "links":
                out.append("\n".join(
                    f"- [{p.name}]({p.relative_to(base).as_posix()})" for p in b[1]
                ))
        return "\n\n".join(out) + "\n"

    def html(self, title: str, base: Path) -> str:
        e = html.escape
        out = [
            "<!DOCTYPE html>", "<html><head><meta charset='utf-8'>", f"<title>{e(title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
            "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 6px}"
            "blockquote{color:#444;border-left:3px solid #bbb;padding-left:8px}"
            "figure{display:inline-block;margin:4px}figcaption{font-size:small}</style>",
            "</head><body>",
        ]
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif kind == "p":
                out.append(f"<p>{e(b[1])}</p>")
            elif kind == "quote":
                out.append(f"<blockquote>{e(b[1])}</blockquote>")
            elif kind == "list":
                out.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b[1]) + "</ul>")
            elif kind == "table":
                head = "".join(f"<th>{e(c)}</th>" for c in b[1])
                body = "".join(
                    "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b[2]
                )
                out.append(f"<table><tr>{head}</tr>{body}</table>")
            elif kind == "img":
                for p, c in zip(b[1], b[2]):
                    data = base64.b64encode(p.read_bytes()).decode("ascii")
                    out.append(
                        f"<figure><img alt='{e(c)}' src='data:image/png;base64,{data}'>"
                        f"<figcaption>{e(c)}</figcaption></figure>"
                    )
            elif kind == "links":
                out.append("<ul>" + "".join(
                    f"<li><a href='{e(p.relative_to(base).as_posix())}'>{e(p.name)}</a></li>"
                    for p in b[1]) + "</ul>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------


def _num(x: float) -> str:
    """Full precision, so CSV readers get back exactly our numbers; inf/nan spelled out."""
    return repr(float(x))


def _write_csv(path: Path, header: list[str], rows: list[list]) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def _z(z: float) -> str:
    return f"z{z:g}"


def _write_csvs(
    out: Path, analyses: list[ConditionStats], rows_by_cond: list[list[Comparison]]
) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    per_gen, runs, summary, comp = [], [], [], []
    for cs, rows in zip(analyses, rows_by_cond):
        cond = cs.condition
        for variant, vs in cs.variants.items():
            rec = vs.recovery if vs.recovery is not None else np.full(cs.n_generations, np.nan)
            for i in range(cs.n_generations):
                per_gen.append(
                    [cond.name, variant, i, int(vs.successes[i]), int(vs.counted[i]), _num(vs.P[i]),
                     _num(vs.wilson_low[i]), _num(vs.wilson_high[i])]
                    + [_num(vs.effort[z].curve[i]) for z in EFFORT_Z]
                    + [_num(vs.mean_best[i]), _num(rec[i])]
                )
            for r in vs.runs:
                for i in range(r.best.size):
                    runs.append([cond.name, variant, r.name, i, _num(r.best[i]), _num(r.mean[i]),
                                 _num(r.evaluations[i]), int(r.done)])
            k, n, lo, hi = vs.final_rate
            row = [cond.name, variant, len(vs.runs), vs.n_done, cs.n_generations, k, n,
                   _num(k / n if n else math.nan), _num(lo), _num(hi)]
            for z in EFFORT_Z:
                e = vs.effort[z]
                row += [_num(e.minimum), "" if e.i_star is None else e.i_star,
                        _num(e.minimum / cond.population_size), _num(e.boot_low), _num(e.boot_high)]
            row += [_num(vs.mean_evaluations), vs.n_success]
            summary.append(row)
        for c in rows:
            comp.append([cond.name, c.quantity, c.variant or "", _num(c.ours),
                         "" if c.paper is None else _num(c.paper.value),
                         "" if c.paper is None else c.paper.figure,
                         "" if c.paper is None else c.paper.sentence])
    eff_cols = [f"effort_{_z(z)}" for z in EFFORT_Z]
    sum_cols = []
    for z in EFFORT_Z:
        sum_cols += [f"min_effort_{_z(z)}", f"i_star_{_z(z)}", f"min_effort_{_z(z)}_generations",
                     f"boot_low_{_z(z)}", f"boot_high_{_z(z)}"]
    return [
        _write_csv(out / "per_generation.csv",
                   ["condition", "variant", "generation", "successes", "runs_counted", "P",
                    "wilson_low", "wilson_high", *eff_cols, "mean_best", "mean_fd_fh"], per_gen),
        _write_csv(out / "runs.csv",
                   ["condition", "variant", "run", "generation", "best", "mean", "evaluations",
                    "done"], runs),
        _write_csv(out / "summary.csv",
                   ["condition", "variant", "runs", "runs_done", "generations", "successes",
                    "runs_counted", "success_rate", "success_rate_low", "success_rate_high",
                    *sum_cols, "mean_evaluations_to_success", "n_success"], summary),
        _write_csv(out / "comparison.csv",
                   ["condition", "quantity", "variant", "ours", "paper", "figure", "sentence"],
                   comp),
    ]


# --------------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------------


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_")


def analyze_experiment(
    exp_dir: str | Path, n_boot: int = 2000, seed: int = 0
) -> tuple[str, dict, list[ConditionStats]]:
    """``(experiment name, top-level experiment.json, per-condition statistics)``.

    The bootstrap draws from ``numpy.random.default_rng(seed)``, so a report is reproducible.
    """
    exp_dir = Path(exp_dir)
    top, conditions = load_experiment(exp_dir)
    name = str(top.get("name") or conditions[0].meta.get("name") or exp_dir.name)
    rng = np.random.default_rng(seed)
    return name, top, [analyze_condition(c, n_boot, rng) for c in conditions]


def write_report(
    exp_dir: str | Path,
    out_dir: str | Path | None = None,
    fmt: Literal["md", "html"] = "md",
    *,
    n_boot: int = 2000,
    seed: int = 0,
    mujoco: bool = False,
    mujoco_copies: int = 1,
    substeps: Sequence[int] = (),
    device: str | None = None,
) -> Path:
    """Write the report of the experiment in ``exp_dir``; returns the report file's path.

    ``fmt``: "md" (Markdown beside ``figures/``) or "html" (one file with images embedded).
    ``n_boot`` bootstrap resamples drawn with ``numpy.random.default_rng(seed)``. ``mujoco``:
    also run every best-of-run gait in MuJoCo (``snakewarp.mujoco_twin``, the ``mujoco`` extra)
    and tabulate its fitness there beside the run's (``csv/mujoco.csv``); with ``mujoco_copies``
    > 1 also both engines' mean over that many copies of each gait's table, all but the first
    perturbed by the run's ``fitness_noise_rad`` (the same perturbations in both; on ``device``
    here). ``substeps``: also
    run every best-of-run gait at each of these physics substep counts (finer steps than the
    run's tell which fitness the step itself made) and tabulate it (``csv/substeps.csv``), on
    ``device`` (default: the device each run used, or the CPU where this machine lacks it).
    """
    if fmt not in ("md", "html"):
        raise ValueError(f"unknown report format {fmt!r}; valid: md, html")
    exp_dir = Path(exp_dir)
    out = Path(out_dir) if out_dir is not None else exp_dir / "report"
    name, top, analyses = analyze_experiment(exp_dir, n_boot, seed)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    rows_by_cond = [comparisons(cs, name) for cs in analyses]

    doc = _Doc()
    _header_section(doc, name, top, analyses, exp_dir)
    for cs, rows in zip(analyses, rows_by_cond):
        _condition_section(doc, cs, rows, out)
    csvs = _write_csvs(out / "csv", analyses, rows_by_cond)
    if mujoco:
        csvs.append(_mujoco_section(doc, analyses, out / "csv" / "mujoco.csv", mujoco_copies,
                                    device))
    if substeps:
        csvs.append(_substeps_section(doc, analyses, substeps, device,
                                      out / "csv" / "substeps.csv"))
    _method_section(doc, n_boot, seed)
    doc.h(2, "Data")
    doc.links(csvs)

    if fmt == "md":
        path = out / "report.md"
        path.write_text(doc.markdown(out), encoding="utf-8")
    else:
        path = out / "report.html"
        path.write_text(doc.html(f"Experiment {name}", out), encoding="utf-8")
    return path


def _header_section(
    doc: _Doc, name: str, top: dict, analyses: list[ConditionStats], exp_dir: Path
) -> None:
    doc.h(1, f"Experiment {name}")
    meta = {**analyses[0].condition.meta, **top}
    keys = ["description", "figure", "scene", "fitness", "runs", "population_size",
            "max_generations", "target_fitness", "seeded", "from"]
    if len(analyses) == 1:
        keys.append("damage")  # several conditions differ in it
    doc.items(
        [f"{k}: {meta[k]}" for k in keys if meta.get(k) is not None]
        + [f"variants: {', '.join(str(v) for v in meta.get('variants', []))}",
           f"experiment directory: {exp_dir}"]
    )
    n_runs = sum(len(cs.condition.runs) for cs in analyses)
    n_done = sum(r.done for cs in analyses for r in cs.condition.runs)
    if n_done < n_runs:
        doc.p(f"Still running: {n_done} of {n_runs} runs have finished. Unfinished runs count "
              "only for the generations they have reached; every number below is provisional.")
    else:
        doc.p(f"All {n_runs} runs have finished.")
    preset = preset_for(name)
    if preset is None:
        doc.p(f"'{name}' is not one of the paper's experiments: no published values to compare.")
    elif preset in PAPER_NOTES:
        doc.p("The paper states no number for this experiment; what it says:")
        doc.quote(PAPER_NOTES[preset])


def _condition_section(doc: _Doc, cs: ConditionStats, rows: list[Comparison], out: Path) -> None:
    cond = cs.condition
    if cond.name:
        doc.h(2, f"Condition {cond.label}")
    level = 3 if cond.name else 2
    if not cond.runs or cs.n_generations == 0:
        doc.p("No generation recorded yet.")
        return

    doc.h(level, "Figures")
    _figures(doc, cs, out / "figures")

    doc.h(level, "Our numbers beside the paper's")
    doc.table(["quantity", "ours", "paper"],
              [[c.description, c.ours_text, c.paper_text] for c in rows])
    sentences: dict[str, str] = {}
    for c in rows:
        if c.paper is not None:
            sentences.setdefault(c.paper.sentence, c.paper.figure)
    for sentence, figure in sentences.items():
        doc.quote(f"{sentence} ({figure})")

    doc.h(level, "Per variant")
    header = ["variant", "runs (finished)", "success rate"]
    header += [f"min I(M,i,{z}) [bootstrap {CONFIDENCE:.0%}]" for z in EFFORT_Z]
    header += ["mean evaluations to success"]
    table = []
    for variant, vs in cs.variants.items():
        k, n, lo, hi = vs.final_rate
        row = [_LABELS.get(variant, variant), f"{len(vs.runs)} ({vs.n_done})",
               f"{k}/{n} [{lo:.2f}–{hi:.2f}]" if n else "n/a"]
        for z in EFFORT_Z:
            e = vs.effort[z]
            at = f" at i = {e.i_star}" if e.i_star is not None else " (no success)"
            interval = f"[{_fmt_int(e.boot_low)}–{_fmt_int(e.boot_high)}]"
            row.append(f"{_fmt_int(e.minimum)}{at} {interval}")
        runs = "run" if vs.n_success == 1 else "runs"
        row.append(f"{_fmt_int(vs.mean_evaluations)} ({vs.n_success} {runs})")
        table.append(row)
    doc.table(header, table)

    replays = [(r, p) for r in cond.runs for p in r.replays]
    if replays:
        doc.h(level, "Replays")
        paths, captions = [], []
        for r, p in replays:
            # Copied, so that the report folder stands alone.
            dest = out / "replay" / (_slug(cond.name) or "_") / r.name / p.name
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(p, dest)
            paths.append(dest)
            captions.append(f"{r.name}: {p.stem}")
        doc.images(paths, captions)


def _mujoco_section(doc: _Doc, analyses: list[ConditionStats], path: Path, copies: int = 1,
                    device: str | None = None) -> Path:
    """Every finished run's best-of-run gait in MuJoCo beside the fitness the run recorded;
    with ``copies`` > 1 also as ensembles of that many perturbed copies in both engines."""
    import lpcsg
    from snakewarp.config import merge
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.mujoco_twin import CHECK_TIMESTEP_S, evaluate_in_mujoco

    if copies < 1:
        raise ValueError(f"report: mujoco copies must be at least 1, got {copies}")
    doc.h(2, "Best-of-run gaits in MuJoCo")
    doc.p(f"Each finished run's best-of-run gait, its angle table run in MuJoCo (the same robot, "
          f"scene and damage; {1e3 * CHECK_TIMESTEP_S:g} ms step; `snakewarp.mujoco_twin`); a run "
          "that scored the mean of perturbed replicas is compared as that mean, over the same "
          "perturbations (generation 0's where the run drew new ones). A "
          "ratio far above 1 means the gait uses something this engine rewards and MuJoCo does "
          "not (physics README, \"Evolved gaits\").")
    if copies > 1:
        doc.p(f"As ensembles: the mean fitness of {copies} copies of each gait's table, all but "
              "the first perturbed by the run's fitness noise (Gaussian, the same perturbations "
              "in both engines), in this engine (at the robot's own step) and in MuJoCo. A gait "
              "evolved on one trial is "
              "often chaotic: its exact table's fitness is one draw, which selection picked "
              "for being high; the ensembles compare what both engines make of its "
              "neighbourhood (physics README, \"Ensembles\").")
    rows, csv_rows = [], []
    for label, g in _best_of_runs(analyses):
        phen = [lpcsg.phenotype(g.tree)]
        mj = evaluate_in_mujoco(phen, g.cfg, ensemble=True)
        here = float(g.recorded_fitness)
        there = float(mj.get("ensemble_fitness", mj["fitness"])[0])
        row = [here, there, _ratio(here, there)]
        if copies > 1:
            ens = merge(_rerun_config(g.cfg, device),
                        {"fitness_replicas": copies, "fitness_resample": False,
                         "fitness_substeps": []})
            here_e = float(SnakeEvaluator.from_config(ens)(phen)[0])
            there_e = float(evaluate_in_mujoco(phen, ens, ensemble=True)["ensemble_fitness"][0])
            row += [here_e, there_e, _ratio(here_e, there_e)]
        rows.append([label, *(f"{x:.2f}" for x in row)])
        csv_rows.append([label, *row, float(mj["heading_deg"][0])])
    ens_cols = [f"ensemble of {copies}", "ensemble in MuJoCo", "ensemble ratio"] \
        if copies > 1 else []
    doc.table(["run", "fitness (run)", "fitness in MuJoCo", "ratio", *ens_cols], rows)
    _median_ratio(doc, [row[3] for row in csv_rows], "")
    if copies > 1:
        _median_ratio(doc, [row[6] for row in csv_rows], f" of the {copies}-copy ensembles")
    ens_csv = ["ensemble_fitness", "mujoco_ensemble_fitness", "ensemble_ratio"] \
        if copies > 1 else []
    return _write_csv(path, ["run", "fitness", "mujoco_fitness", "ratio", *ens_csv,
                             "mujoco_heading_deg"], csv_rows)


def _rerun_config(cfg, device: str | None):
    """A run's config for re-running its gaits here: on ``device`` if given, else on the run's
    own device, or the CPU where this machine lacks it (a run evolved on a GPU, reported
    without one)."""
    from snakewarp.config import merge
    from snakewarp.physics import check_device

    if device is None:
        try:
            check_device(cfg.device)
            return cfg
        except ValueError:
            device = "cpu"
    return merge(cfg, {"device": device})


def _ratio(here: float, there: float) -> float:
    return here / there if there > 0 else math.inf


def _substeps_section(doc: _Doc, analyses: list[ConditionStats], substeps: Sequence[int],
                      device: str | None, path: Path) -> Path:
    """Every finished run's best-of-run gait at each of ``substeps`` physics substeps per
    control step, beside the fitness the run recorded."""
    import lpcsg
    from snakewarp.config import merge
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.fitness import self_contact_share

    counts = sorted({int(n) for n in substeps})
    if counts[0] < 1:
        raise ValueError(f"report: substeps must be positive, got {counts[0]}")
    gaits = list(_best_of_runs(analyses))
    fits = np.zeros((len(gaits), len(counts)))
    touch = np.zeros(len(gaits))  # share of the run's own trial in self contact
    # the gaits of one trial setting, on the device they run on here (the runs of most
    # experiments share one: they differ in seed, GP variant and, dealt over devices, device)
    # in one launch per count
    settings = [_rerun_config(g.cfg, device) for _, g in gaits]
    groups: dict[str, list[int]] = {}
    for k, cfg in enumerate(settings):
        groups.setdefault(cfg.model_dump_json(exclude={"seed", "gp"}), []).append(k)
    for members in groups.values():
        cfg = settings[members[0]]
        phens = [lpcsg.phenotype(gaits[k][1].tree) for k in members]
        roll = SnakeEvaluator.from_config(cfg).rollout(phens, record="segments")
        touch[members] = self_contact_share(roll.segments, cfg.snake.radius_m)
        for c, n in enumerate(counts):
            fits[members, c] = SnakeEvaluator.from_config(
                merge(cfg, {"snake.substeps": n, "fitness_substeps": []}))(phens)
    doc.h(2, "Best-of-run gaits at other physics steps")
    finest = counts[-1]
    doc.p(f"Each finished run's best-of-run gait simulated again with {', '.join(map(str, counts))}"
          " physics substeps per control step (the same trial, scene, damage and fitness rule: "
          "for a run that scored perturbed replicas, their mean over generation 0's "
          "perturbations; for one that bounded how much a snake may touch itself, 0 where the "
          "gait touches itself more at that step). A fitness "
          "that falls as the step is refined was made by the step (physics README, \"Self-contact "
          "friction creeps at the default step\"), most often in gaits that touch themselves "
          "(self contacts: the share of the run's own trial, unperturbed, at which two segments "
          f"that are not neighbours touch); the ratio is the run's fitness over the one at {finest}"
          " substeps.")
    rows, csv_rows = [], []
    for (label, g), f, t in zip(gaits, fits, touch):
        here = float(g.recorded_fitness)
        ratio = _ratio(here, f[-1])
        rows.append([label, f"{here:.2f} ({g.cfg.snake.substeps})", f"{100 * t:.0f} %",
                     *(f"{x:.2f}" for x in f), f"{ratio:.2f}"])
        csv_rows.append([label, g.cfg.snake.substeps, here, float(t), *f.tolist(), ratio])
    doc.table(["run", "fitness (run; its substeps)", "self contacts",
               *(f"at {n}" for n in counts), f"ratio to {finest}"], rows)
    _median_ratio(doc, [row[-1] for row in csv_rows], f" to the fitness at {finest} substeps")
    return _write_csv(path, ["run", "substeps", "fitness", "self_contact_share",
                             *(f"fitness_{n}" for n in counts), f"ratio_{finest}"], csv_rows)


def _best_of_runs(analyses: list[ConditionStats]) -> Iterator[tuple[str, Genotype]]:
    """(label, best-of-run genotype) of every finished run, condition by condition."""
    from snakewarp.replay import load_genotype

    for cs in analyses:
        for r in cs.condition.runs:
            if r.done:
                label = f"{cs.condition.name}/{r.name}" if cs.condition.name else r.name
                yield label, load_genotype(r.path)


def _median_ratio(doc: _Doc, ratios: list[float], of: str) -> None:
    if ratios:
        ratios = sorted(ratios)
        doc.p(f"Median ratio{of} {ratios[len(ratios) // 2]:.2f} over {len(ratios)} gaits "
              f"(range {ratios[0]:.2f}-{ratios[-1]:.2f}).")


def _figures(doc: _Doc, cs: ConditionStats, figs: Path) -> None:
    """Panels (a), (b) per variant, (c), and Fd/Fh for a damage condition."""
    cond = cs.condition
    prefix = f"{_slug(cond.name)}-" if cond.name else ""
    where = f" ({cond.label})" if cond.label else ""
    values = np.concatenate([r.best[np.isfinite(r.best)] for r in cond.runs] + [[cond.target]])
    low = min(values.min(), 0.0)
    pad = 0.05 * max(values.max() - low, 1.0)
    ylim = (low - pad, values.max() + pad)  # (a) and (b) on the same scale
    paths, captions = [], []
    others = iter("defghijklmnopqrstuvwxyz")
    for variant, vs in cs.variants.items():
        letter = {"lms": "a", "canonical": "b"}.get(variant) or next(others)
        title = f"({letter}) {_LABELS.get(variant, variant)}{where}"
        path = figs / f"{prefix}convergence-{_slug(variant)}.png"
        paths.append(_convergence_figure(cs, variant, ylim, path, title))
        running = " (dashed: still running)" if vs.n_done < len(vs.runs) else ""
        captions.append(f"{title}: best fitness of each of {len(vs.runs)} runs{running}")
    path = figs / f"{prefix}success-effort.png"
    paths.append(_success_figure(cs, path, f"(c) probability of success{where}"))
    captions.append(f"(c) P(M, i) with Wilson {CONFIDENCE:.0%} band; I(M, i, 0.9) solid and "
                    "I(M, i, 0.99) dotted, minimum marked")
    if any(vs.recovery is not None for vs in cs.variants.values()):
        paths.append(_recovery_figure(cs, figs / f"{prefix}recovery.png", f"Fd/Fh{where}"))
        captions.append(f"Fd/Fh by generation, Fh = {cond.healthy_best_fitness:g} (healthy best)")
    elif cond.damaged_segments:
        doc.p(f"No Fd/Fh curve: {cond.path / 'experiment.json'} has no 'healthy_best_fitness'.")
    doc.images(paths, captions)


def _method_section(doc: _Doc, n_boot: int, seed: int) -> None:
    doc.h(2, "Method")
    doc.items([
        "A run succeeds at the first generation whose best fitness is > the target fitness "
        "(the paper's termination criterion); "
        "generation 0 is the initial population. A finished run that succeeded counts as a "
        "success for all later generations, one that stopped without success as a failure.",
        "P(M, i): fraction of runs succeeded by generation i (Koza's cumulative probability of "
        f"success); band: Wilson score interval, {CONFIDENCE:.0%}.",
        "I(M, i, z) = M · (i + 1) · ceil(log(1 − z) / log(1 − P(M, i))) individuals (Koza); "
        "the paper's 'effort in generations' is I / M.",
        "The minimum of I over i is biased at few runs: the interval beside it is a percentile "
        f"bootstrap over runs ({n_boot} resamples, seed {seed}); a resample without success "
        "has infinite effort.",
        "Mean evaluations to success: mean over successful runs of the cumulative number of "
        "individuals evaluated up to the generation of success.",
        "Effort ratio: canonical / LMS minimum effort at z = 0.9, comparable to the paper's "
        "'n times faster'. Convergence speed-up: generations (i + 1) each variant's mean "
        "best-fitness curve needs to reach the lower of the two final values, canonical / LMS.",
        "Fd/Fh: best fitness of the damaged population over Fh (experiment.json "
        "'healthy_best_fitness'), averaged over runs.",
    ])
