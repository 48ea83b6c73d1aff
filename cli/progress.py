"""Per-generation progress: a live rich table on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.live import Live
from rich.table import Table

_COLUMNS = ("run", "gen", "best", "mean", "K_LMS", "C_s", "LMS", "s/gen")


class GenerationProgress:
    """Shows the latest generation of each run; use as a context manager around the runs."""

    def __init__(self, console: Console | None = None, plain: bool | None = None):
        self.console = console or Console(stderr=True)
        self.plain = (not self.console.is_terminal) if plain is None else plain
        self.rows: dict[str, dict] = {}
        self._live: Live | None = None
        self._t0 = time.perf_counter()

    def __enter__(self) -> GenerationProgress:
        if not self.plain:
            self._live = Live(self._table(), console=self.console, refresh_per_second=4)
            self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.__exit__(*exc)

    def _table(self) -> Table:
        t = Table(title=f"snakewarp  {time.perf_counter() - self._t0:.0f} s", expand=False)
        for c in _COLUMNS:
            t.add_column(c, justify="right")
        for name, r in self.rows.items():
            t.add_row(name, str(r["generation"]), f"{r['best']:.2f}", f"{r['mean']:.2f}",
                      str(r["k_lms"]), str(r["stagnation"]), str(r["lms_size"]),
                      f"{r['seconds']:.2f}")
        return t

    def __call__(self, run, rec: dict) -> None:
        name = run.path.name
        self.rows[name] = rec
        if self._live is not None:
            self._live.update(self._table())
        else:
            print(f"{name} gen {rec['generation']:3d}  best {rec['best']:8.3f}  "
                  f"mean {rec['mean']:8.3f}  K_LMS {rec['k_lms']}  C_s {rec['stagnation']}  "
                  f"LMS {rec['lms_size']:4d}  {rec['seconds']:.2f} s/gen", file=sys.stderr,
                  flush=True)
