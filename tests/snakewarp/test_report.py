"""snakewarp.report on synthetic experiment directories."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from lpcsg import stats
from snakewarp import paper_values as pv
from snakewarp.report import ExperimentFormatError, load_experiment, write_report

M = 20
TARGET = 100.0
MAX_GEN = 12


def make_curve(success_at: int | None, length: int, start: float = 20.0) -> np.ndarray:
    """Best fitness per generation: rising below target, at 105 from ``success_at`` on."""
    c = np.linspace(start, 95.0, length)
    if success_at is not None:
        c = c[: success_at + 1]
        c[success_at] = 105.0
    return c


def write_run(runs_dir: Path, name: str, best: np.ndarray, done: bool = True) -> Path:
    d = runs_dir / name
    d.mkdir(parents=True)
    lines = [
        json.dumps({"generation": i, "best": float(b), "mean": float(b) / 2, "k_lms": 3,
                    "stagnation": 0, "lms_size": 0, "evaluations": M * (i + 1) - 4 * i,
                    "seconds": 0.01})
        for i, b in enumerate(best)
    ]
    (d / "stats.jsonl").write_text("".join(line + "\n" for line in lines))
    (d / "best.xml").write_text("<GP/>")
    if done:
        (d / "done").write_text("")
    return d


def write_experiment(
    root: Path,
    name: str,
    lms: list[int | None],
    canonical: list[int | None],
    running: set[str] = frozenset(),
    **extra,
) -> Path:
    """An experiment dir; ``lms``/``canonical`` give each run's success generation (None: fails)."""
    root.mkdir(parents=True, exist_ok=True)
    meta = {"name": name, "variants": ["lms", "canonical"], "runs": len(lms),
            "target_fitness": TARGET, "population_size": M, "max_generations": MAX_GEN,
            "scene": "flat", "fitness": "any", "damage": 0, **extra}
    (root / "experiment.json").write_text(json.dumps(meta))
    for variant, gens in (("lms", lms), ("canonical", canonical)):
        for k, g in enumerate(gens):
            run = f"{variant}-{k}"
            length = 5 if run in running else MAX_GEN + 1
            write_run(root / "runs", run, make_curve(g, length), done=run not in running)
    return root


def read_csv(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def assert_png(path: Path) -> None:
    assert path.exists() and path.stat().st_size > 0, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 50


LMS = [2, 3, 3, 4, 5, 5, 6, 8, 9, None]
CANONICAL = [4, 7, 9, 11, None, None, None, None, None, None]


@pytest.fixture
def fig5(tmp_path: Path) -> Path:
    return write_experiment(tmp_path / "exp", "fig5-any", LMS, CANONICAL)


def test_markdown_report_files_and_pngs(fig5: Path, tmp_path: Path):
    report = write_report(fig5, tmp_path / "out", n_boot=200)
    assert report == tmp_path / "out" / "report.md"
    text = report.read_text()
    for name in ("convergence-lms.png", "convergence-canonical.png", "success-effort.png"):
        assert_png(tmp_path / "out" / "figures" / name)
        assert f"figures/{name}" in text
    for name in ("per_generation.csv", "runs.csv", "summary.csv", "comparison.csv"):
        assert (tmp_path / "out" / "csv" / name).exists()
        assert f"csv/{name}" in text
    assert "All 20 runs have finished." in text


def test_csv_numbers_match_lpcsg_stats(fig5: Path, tmp_path: Path):
    write_report(fig5, tmp_path / "out", n_boot=200, seed=5)
    out = tmp_path / "out" / "csv"
    per_gen = read_csv(out / "per_generation.csv")
    summary = {r["variant"]: r for r in read_csv(out / "summary.csv")}
    for variant, gens in (("lms", LMS), ("canonical", CANONICAL)):
        curves = [make_curve(g, MAX_GEN + 1) for g in gens]
        n_gen = MAX_GEN + 1
        p = stats.probability_of_success(curves, TARGET, n_gen)
        rows = [r for r in per_gen if r["variant"] == variant]
        assert [int(r["generation"]) for r in rows] == list(range(n_gen))
        np.testing.assert_array_equal([float(r["P"]) for r in rows], p)
        lo, hi = stats.wilson_interval(*stats.success_counts(curves, TARGET, n_gen))
        np.testing.assert_array_equal([float(r["wilson_low"]) for r in rows], lo)
        np.testing.assert_array_equal([float(r["wilson_high"]) for r in rows], hi)
        for z in (0.9, 0.99):
            np.testing.assert_array_equal(
                [float(r[f"effort_z{z:g}"]) for r in rows], stats.computational_effort(p, M, z)
            )
            i_min, i_star = stats.minimum_effort(p, M, z)
            s = summary[variant]
            assert float(s[f"min_effort_z{z:g}"]) == i_min
            assert s[f"i_star_z{z:g}"] == ("" if i_star is None else str(i_star))
        evals = [M * (np.arange(len(c)) + 1) - 4 * np.arange(len(c)) for c in curves]
        mean, n = stats.mean_evaluations_to_success(evals, curves, TARGET)
        assert float(summary[variant]["mean_evaluations_to_success"]) == pytest.approx(mean)
        assert int(summary[variant]["n_success"]) == n
        assert int(summary[variant]["successes"]) == sum(g is not None for g in gens)
    # The bootstrap interval is reproducible from the seed and brackets the point estimate.
    again = tmp_path / "again"
    write_report(fig5, again, n_boot=200, seed=5)
    assert read_csv(again / "csv" / "summary.csv") == read_csv(out / "summary.csv")
    s = summary["lms"]
    assert float(s["boot_low_z0.9"]) <= float(s["min_effort_z0.9"]) <= float(s["boot_high_z0.9"])


def test_runs_csv_holds_every_generation_of_every_run(fig5: Path, tmp_path: Path):
    write_report(fig5, tmp_path / "out", n_boot=50)
    rows = read_csv(tmp_path / "out" / "csv" / "runs.csv")
    lms3 = [r for r in rows if r["run"] == "lms-3"]
    expected = make_curve(4, MAX_GEN + 1)
    assert [float(r["best"]) for r in lms3] == list(expected)
    assert len(rows) == sum(len(make_curve(g, MAX_GEN + 1)) for g in LMS + CANONICAL)


def test_markdown_puts_paper_value_beside_ours(fig5: Path, tmp_path: Path):
    text = write_report(fig5, tmp_path / "out", n_boot=50).read_text()
    lms_curves = [make_curve(g, MAX_GEN + 1) for g in LMS]
    can_curves = [make_curve(g, MAX_GEN + 1) for g in CANONICAL]
    i_lms, _ = stats.minimum_effort(stats.probability_of_success(lms_curves, TARGET, 13), M)
    i_can, _ = stats.minimum_effort(stats.probability_of_success(can_curves, TARGET, 13), M)
    ratio = stats.effort_ratio(i_can, i_lms)
    row = next(line for line in text.splitlines() if line.startswith("| effort ratio"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1].startswith(f"{ratio:.2f} (bootstrap 95%: ") and cells[2] == "≈ 1.6"
    low, high = (float(x) for x in cells[1].split(": ")[1].rstrip(")").split("–"))
    assert low <= ratio <= high
    row = next(line for line in text.splitlines() if "I(M, i, 0.9) / M" in line and "LMS" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1].startswith(f"{i_lms / M:.1f}") and cells[2] == "≈ 20"
    assert "about 1.6 times faster than canonical GP" in text  # the sentence is quoted
    comp = read_csv(tmp_path / "out" / "csv" / "comparison.csv")
    speedup = next(r for r in comp if r["quantity"] == "effort_speedup")
    assert float(speedup["ours"]) == pytest.approx(ratio) and float(speedup["paper"]) == 1.6


def test_html_report_embeds_images(fig5: Path, tmp_path: Path):
    report = write_report(fig5, tmp_path / "out", fmt="html", n_boot=50)
    assert report.name == "report.html"
    text = report.read_text()
    assert text.count("data:image/png;base64,") == 3
    assert "≈ 1.6" in text


def test_unknown_format_is_rejected(fig5: Path, tmp_path: Path):
    with pytest.raises(ValueError, match="valid: md, html"):
        write_report(fig5, tmp_path / "out", fmt="pdf")  # type: ignore[arg-type]


def test_running_experiment(tmp_path: Path):
    exp = write_experiment(
        tmp_path / "exp", "fig5-any", [2, None, None], [None, None, None],
        running={"lms-1", "canonical-2"},
    )
    (exp / "runs" / "lms-3").mkdir()  # started, no generation recorded yet
    text = write_report(exp, n_boot=50).read_text()
    assert (exp / "report" / "report.md").exists()
    assert "Still running: 4 of 7 runs have finished." in text
    per_gen = read_csv(exp / "report" / "csv" / "per_generation.csv")
    rows = [r for r in per_gen if r["variant"] == "lms"]
    # Generations 0-4: 4 runs counted (lms-3 has none); later: lms-1 and lms-3 drop out.
    assert [int(r["runs_counted"]) for r in rows] == [3] * 5 + [2] * 8
    assert float(rows[-1]["P"]) == 0.5


def test_damage_conditions(tmp_path: Path):
    exp = tmp_path / "damage"
    exp.mkdir()
    (exp / "experiment.json").write_text(json.dumps({"name": "fig14-damage"}))
    for n in (1, 2, 8):
        write_experiment(exp / f"damage-{n}", "fig14-damage", [None, 3], [None, None],
                         damage=n, healthy_best_fitness=90.0)
    (exp / "damage-2" / "runs" / "lms-0" / "replay").mkdir()
    (exp / "damage-2" / "runs" / "lms-0" / "replay" / "final.png").write_bytes(_tiny_png())
    top, conditions = load_experiment(exp)
    assert [c.name for c in conditions] == ["damage-1", "damage-2", "damage-8"]
    report = write_report(exp, tmp_path / "out", n_boot=50)
    text = report.read_text()
    for n in (1, 2, 8):
        assert_png(tmp_path / "out" / "figures" / f"damage-{n}-recovery.png")
        assert f"figures/damage-{n}-convergence-lms.png" in text
    assert (tmp_path / "out" / "replay" / "damage-2" / "lms-0" / "final.png").exists()
    assert "replay/damage-2/lms-0/final.png" in text
    # Fd/Fh in the CSV is the mean of best / Fh over runs, carried forward after success.
    rows = read_csv(tmp_path / "out" / "csv" / "per_generation.csv")
    lms1 = [r for r in rows if r["condition"] == "damage-1" and r["variant"] == "lms"]
    padded = stats.carry_forward([make_curve(None, 13), make_curve(3, 13)], 13)
    np.testing.assert_allclose([float(r["mean_fd_fh"]) for r in lms1], padded.mean(0) / 90.0)
    # The paper's numbers for 8 damaged segments stand beside ours: 68% / 72%.
    comp = read_csv(tmp_path / "out" / "csv" / "comparison.csv")
    final8 = {r["variant"]: r for r in comp
              if r["condition"] == "damage-8" and r["quantity"] == "final_recovery"}
    assert float(final8["canonical"]["paper"]) == 0.68 and float(final8["lms"]["paper"]) == 0.72
    assert float(final8["lms"]["ours"]) == pytest.approx((95.0 + 105.0) / 2 / 90.0)
    assert "| 72% |" in text and "| 68% |" in text


def _tiny_png() -> bytes:
    import io

    from matplotlib.figure import Figure

    buf = io.BytesIO()
    Figure(figsize=(1, 1)).savefig(buf, format="png")
    return buf.getvalue()


def test_damage_without_healthy_fitness_says_so(tmp_path: Path):
    exp = write_experiment(tmp_path / "exp", "fig14-damage", [3], [None], damage=4)
    text = write_report(exp, n_boot=20).read_text()
    assert "has no 'healthy_best_fitness'" in text


def test_experiment_without_paper_numbers(tmp_path: Path):
    exp = write_experiment(tmp_path / "exp", "fig11-13-generality", [1], [2])
    text = write_report(exp, n_boot=20).read_text()
    assert "The paper states no number" in text
    exp = write_experiment(tmp_path / "mine", "my-own", [1], [2])
    assert "no published values" in write_report(exp, n_boot=20).read_text()


def test_format_errors_name_the_file(tmp_path: Path):
    exp = write_experiment(tmp_path / "exp", "fig5-any", [1], [2])
    stats_file = exp / "runs" / "lms-0" / "stats.jsonl"
    stats_file.write_text('{"generation": 0, "best": 1.0}\n{"generation": 2, "best": 1.0}\n')
    with pytest.raises(ExperimentFormatError, match=r"lms-0/stats.jsonl:2: field 'generation'"):
        write_report(exp)
    stats_file.write_text('{"generation": 0, "best": 1.0}\nnot json\n')
    with pytest.raises(ExperimentFormatError, match=r"stats.jsonl:2: not valid JSON"):
        write_report(exp)
    stats_file.write_text('{"generation": 0}\n')
    with pytest.raises(ExperimentFormatError, match=r"stats.jsonl:1: missing field 'best'"):
        write_report(exp)
    (exp / "experiment.json").write_text(json.dumps({"name": "x"}))
    stats_file.write_text('{"generation": 0, "best": 1.0}\n')
    with pytest.raises(ExperimentFormatError, match=r"json: missing field 'target_fitness'"):
        write_report(exp)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ExperimentFormatError, match="neither runs/"):
        write_report(tmp_path / "empty")
    with pytest.raises(ExperimentFormatError, match="no such experiment directory"):
        write_report(tmp_path / "missing")


PAPER = Path(__file__).parents[3] / "shared" / "paper" / "learned-mutation-strategies-snakebot.md"


@pytest.mark.skipif(not PAPER.exists(), reason=f"{PAPER} not present")
def test_paper_values_quote_the_paper_verbatim():
    text = " ".join(PAPER.read_text().split())
    for values in pv.PAPER_VALUES.values():
        for v in values:
            assert v.sentence in text, v.sentence
    for note in pv.PAPER_NOTES.values():
        assert note in text


def test_paper_values_cover_every_preset():
    assert set(pv.PAPER_VALUES) == {"fig5-any", "fig6-forward", "fig7-tunnel", "fig8-challenging",
                                   "fig11-13-generality", "fig14-damage"}
    assert [v.value for v in pv.paper_values("fig14-damage", 4)] == [0.77, 0.92]
    assert pv.preset_for("fig5-any-small") == "fig5-any"
    assert pv.paper_values("unknown") == ()
    assert math.isclose(
        next(v.value for v in pv.paper_values("fig5-any") if v.quantity == "effort_speedup"), 1.6
    )
