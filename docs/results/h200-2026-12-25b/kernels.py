"""The kernel files this folder's trees differ from HEAD (844d03d) by, written as
``_trees/_kNNNN.py`` (loop_variants.py's ``_k`` trees: the kept loops and one sweep loop more,
by its line in feade0c's file) and ``_trees/_c.py`` (every sweep loop but the back
substitution's, 1761: the kernel kept).

    python docs/results/h200-2026-12-25b/kernels.py   # from the root, before run.sh
"""
import importlib.util
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location(
    "loop_variants", HERE.parent / "h200-2026-12-25" / "loop_variants.py")
lv = importlib.util.module_from_spec(spec)
spec.loader.exec_module(lv)

KEPT = lv.F + lv.G1 + lv.G2
FILES = {**{f"_k{n}": KEPT + [n] for n in lv.G3 + lv.G4},
         "_c": KEPT + [n for n in lv.G3 + lv.G4 if n != 1761]}


def main() -> None:
    feade0c = subprocess.run(["git", "show", "feade0c:snakewarp/physics/_kernels.py"],
                             check=True, capture_output=True, text=True).stdout
    Path("_trees").mkdir(exist_ok=True)
    for name, lines in FILES.items():
        src = feade0c.split("\n")
        for n in sorted(lines, reverse=True):  # inner loops first, so line numbers hold
            lv.to_while(src, n)
        Path("_trees", f"{name}.py").write_text("\n".join(src))


if __name__ == "__main__":
    main()
