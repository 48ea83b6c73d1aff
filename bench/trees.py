"""Another tree's snakewarp in a process of its own: the benches' ``--baseline DIR``."""

from __future__ import annotations

import os
from pathlib import Path


def tree_env(tree: Path, *also: Path) -> dict[str, str]:
    """``os.environ`` with ``tree`` (then ``also``) first on PYTHONPATH, so that a child process
    imports that tree's ``snakewarp`` and ``bench`` before any other."""
    rest = [os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), *map(str, also), *rest]))
