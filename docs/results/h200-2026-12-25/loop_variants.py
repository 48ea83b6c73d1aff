"""The loop variants timed in this folder: trees of feade0c with some of its ``range`` loops in
``snakewarp/physics/_kernels.py`` rewritten as ``while`` loops (by line in feade0c's file).

    python docs/results/h200-2026-12-25/loop_variants.py   # from the root: writes _v1 ... _k1836

The same rewrite of every group gives 43362bd's kernel file (less its module docstring's note);
of F, G1 and G2, 98cb67d's (the one kept).
"""
import re
import subprocess
from pathlib import Path

F = [820, 891, 892, 1088, 1168]  # the contact functions, the joint stops, the chain's bounds
G1 = [1517, 1537, 1919, 1936, 1966, 1988, 2026]  # predict, zeroing, apply, servos, limit check
G2 = [1557, 1618]  # the joint rows, the held inverse masses
G3 = [1651, 1677, 1702, 1761]  # the sweeps: Gram blocks, terms, recursion, back substitution
G4 = [1785, 1832, 1836]  # the sweeps: contact release, first-sweep check, active set
TREES = {"_v1": F, "_v2": G1 + G2 + G3 + G4, "_v3": [820, 1088, 1168] + G1 + G2 + G3 + G4,
         "_g1": F + G1, "_g2": F + G2, "_g3": F + G3, "_g4": F + G4,
         # not yet timed: the kept tree with one of the sweeps' loops more each
         **{f"_k{n}": F + G1 + G2 + [n] for n in G3 + G4}}


def to_while(src: list[str], n: int) -> None:
    """Line ``n`` (1-based), ``for V in range(...)``, and its body as a while loop, in place."""
    i = n - 1
    ind, var, args, tail = re.match(r"^(\s*)for (\w+) in range\((.*)\):(.*)$", src[i]).groups()
    parts, depth, cur = [], 0, ""
    for ch in args:
        depth += (ch in "([") - (ch in ")]")
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    parts.append(cur.strip())
    start, end, step = (["0"] + parts + ["1"])[:3] if len(parts) == 1 else (
        parts + ["1"] if len(parts) == 2 else parts)
    last = i
    for j in range(i + 1, len(src)):
        line = src[j]
        if line.strip() and not line.strip().startswith("#"):
            if len(line) - len(line.lstrip()) <= len(ind):
                break
            last = j
    body = src[i + 1:last + 1]
    body_ind = next(b[:len(b) - len(b.lstrip())] for b in body if b.strip())
    assert not any(re.search(r"\bcontinue\b", b) for b in body), n
    first = f"{ind}{var} = " + ("int(0)  # noqa: UP018, RUF046" if start == "0" else start)
    src[i:last + 1] = [first, f"{ind}while {var} < {end}:{tail}", *body,
                       f"{body_ind}{var} += {step}"]


def main() -> None:
    for tree, lines in TREES.items():
        Path(tree).mkdir()
        archive = subprocess.run(["git", "archive", "feade0c", "snakewarp", "lpcsg", "cli", "bench",
                                  "grammars", "pyproject.toml", "tests/hardening"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tree], input=archive, check=True)
        path = Path(tree) / "snakewarp/physics/_kernels.py"
        src = path.read_text().split("\n")
        for n in sorted(lines, reverse=True):  # inner loops first, so line numbers hold
            to_while(src, n)
        path.write_text("\n".join(src))


if __name__ == "__main__":
    main()
