"""Shared helpers of the CLI tests."""

import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = ROOT / "grammars" / "snake.bnf"
#: A run small enough for a test: 12 snakes, 20 control steps (1 s), up to 4 generations.
TINY = {"gp": {"population_size": 12, "max_generations": 4, "elitism": 2},
        "snake": {"n_steps": 20}}


def write_tiny_config(folder: Path) -> Path:
    """A JSON config file (YAML is a superset) for the tiny run."""
    p = folder / "tiny.json"
    p.write_text(json.dumps(TINY))
    return p


def snakewarp_cmd(*args: str) -> list[str]:
    """The CLI as a subprocess command line (the installed entry point's module)."""
    return [sys.executable, "-m", "cli.app", *args]


def subprocess_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def comparable(run_dir: Path) -> dict:
    """What must be identical between an interrupted-and-resumed and an uninterrupted run."""
    ckpt = json.loads((run_dir / "checkpoint.json").read_text())
    hist = [{k: v for k, v in h.items() if k not in ("seconds", "timings")}
            for h in ckpt["history"]]
    engine = {k: v for k, v in ckpt["engine"].items() if "time" not in k}
    return {"history": hist, "best_xml": ckpt["best_xml"], "best": ckpt["best_fitness"],
            "engine": engine}
