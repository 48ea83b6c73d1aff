"""Shared machinery of the hardening tests and of ``scripts/robustness.py``.

Fuzz strategies (genotype XML, config YAML, expressions), the checks each fuzzed input must
pass, a SIGKILL-and-resume loop for the CLI, run-directory integrity checks, write-failure
injection and resident-memory probes. Everything takes its randomness from an explicit
``numpy.random.Generator`` or from hypothesis.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from lxml import etree

import lpcsg

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = ROOT / "grammars" / "snake.bnf"
sys.path.insert(0, str(ROOT / "tests" / "cli"))
from clikit import TINY, comparable, snakewarp_cmd, subprocess_env

#: Re-exported from tests/cli/clikit.py: the CLI tests' tiny run and their notion of "identical".
REEXPORTED = (TINY, comparable, snakewarp_cmd, subprocess_env)

#: Per-example time limit of every fuzzed input (ms); the machine is shared, so generous.
DEADLINE_MS = 1500
#: hypothesis examples per fuzz test; the robustness script raises it.
FUZZ_EXAMPLES = int(os.environ.get("HARDENING_FUZZ_EXAMPLES", "150"))


def snake_grammar() -> lpcsg.Grammar:
    return lpcsg.Grammar.from_file(GRAMMAR)


def tiny_config(**gp) -> dict:
    """TINY (12 snakes, 20 control steps) with GP fields overridden, e.g. max_generations."""
    return {"gp": {**TINY["gp"], **gp}, "snake": dict(TINY["snake"])}


def write_config(folder: Path, cfg: dict, name: str = "tiny.json") -> Path:
    p = Path(folder) / name
    p.write_text(json.dumps(cfg))
    return p


# -- genotype XML ------------------------------------------------------------------------------

def tree_pool(grammar: lpcsg.Grammar, n: int = 24, seed: int = 0) -> list[str]:
    """Serialisations of real trees: ramped half-and-half, plus full/grow trees at the default
    depth (20) and size (300) limits of GPConfig."""
    rng = np.random.default_rng(seed)
    cfg = lpcsg.GPConfig()
    trees = lpcsg.ramped_half_and_half(grammar, rng, n, cfg.init_min_depth, cfg.init_max_depth,
                                       max_size=cfg.max_size)
    for method in ("full", "grow"):
        for _ in range(3):
            trees.append(lpcsg.generate(grammar, rng, cfg.max_depth, method=method,
                                        max_size=cfg.max_size))
    return [lpcsg.to_xml(t) for t in trees]


#: Pieces inserted into serialisations: markup, entities, DTDs, control characters, non-ASCII.
XML_PIECES = ["<", ">", "&", "&amp;", "&lt;", "&#0;", "&#x1F600;", "&nosuch;", "]]>", "<!--",
              "-->", "<!-- c -->", "<?pi x?>", "<![CDATA[ ; ]]>", "\x00", "\x01", "é", "\u2028",
              '"', "'", "<GP>", "</GP>", "</STM>", " alt='1'", ' nt="STM"', " ; ", "(", ")",
              "<!DOCTYPE GP [<!ENTITY e ' ; '>]>", "<?xml version='1.0'?>", "\r\n", "\t",
              "<STM nt='STM' alt='2'><VAR nt='VAR' alt='0'>time</VAR></STM>", "xmlns='urn:x'",
              "<xi:include xmlns:xi='http://www.w3.org/2001/XInclude' href='/etc/passwd'/>"]
ALT_VALUES = ["", "-1", "0", "1", "2", "3", "4", "5", "20", "21", "99", "01", " 1", "1 ", "+1",
              "1.0", "x", "\u0661", "99999999999999999999999", "0x1"]
NAME_VALUES = ["GP", "STM", "STM1", "STM2", "OP1", "OP2", "VAR", "CONST_x10", "CONST_PI", "stm",
               "X", "_", "a-b", "ns:STM"]


def _mutate_tree(xml: str, draw) -> str:
    """Element-level damage to a real tree: drop, rename, wrong alt/nt, extra text, swaps."""
    root = etree.fromstring(xml)
    for _ in range(draw(st.integers(1, 3))):
        elems = list(root.iter())
        e = elems[draw(st.integers(0, len(elems) - 1))]
        op = draw(st.sampled_from(["drop", "rename", "alt", "nt", "attr", "text", "tail",
                                   "swap", "duplicate", "wrap", "strip-attrs"]))
        parent = e.getparent()
        if op == "drop" and parent is not None:
            if draw(st.booleans()) and e.tail:
                prev = e.getprevious()
                if prev is not None:
                    prev.tail = (prev.tail or "") + e.tail
                else:
                    parent.text = (parent.text or "") + e.tail
            parent.remove(e)
        elif op == "rename":
            name = draw(st.sampled_from(NAME_VALUES))
            e.tag = name.replace("ns:", "{urn:x}")
        elif op == "alt":
            e.set("alt", draw(st.sampled_from(ALT_VALUES)))
        elif op == "nt":
            if draw(st.booleans()):
                e.attrib.pop("nt", None)
            else:
                e.set("nt", draw(st.sampled_from(NAME_VALUES[:-1])))
        elif op == "attr":
            e.set(draw(st.sampled_from(["extra", "alt2", "id"])), "1")
        elif op == "text":
            e.text = draw(st.sampled_from(["", " ", "(", "sin", " ; ", "x"])) \
                + (e.text or "")
        elif op == "tail" and parent is not None:
            e.tail = (e.tail or "") + draw(st.sampled_from([" ", ")", " ; ", "z"]))
        elif op == "swap" and len(elems) > 2:
            other = elems[draw(st.integers(1, len(elems) - 1))]
            if e is not root and other is not e and e not in other.iterancestors() \
                    and other not in e.iterancestors():
                ce, co = lpcsg.clone(e), lpcsg.clone(other)
                ce.tail, co.tail = other.tail, e.tail
                pe, po = e.getparent(), other.getparent()
                pe[pe.index(e)] = co
                po[po.index(other)] = ce
        elif op == "duplicate" and parent is not None:
            parent.insert(parent.index(e), lpcsg.clone(e))
        elif op == "wrap" and parent is not None:
            w = etree.Element(draw(st.sampled_from(NAME_VALUES[:9])), nt="STM", alt="0")
            i = parent.index(e)
            w.tail, e.tail = e.tail, None
            parent.remove(e)
            w.append(e)
            parent.insert(i, w)
        elif op == "strip-attrs":
            e.attrib.clear()
    return etree.tostring(root, encoding="unicode")


def _mutate_text(text: str, draw) -> str:
    """Character-level damage: truncation, inserted markup pieces, deleted or repeated spans."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["truncate", "insert", "delete", "repeat", "replace"]))
        if op == "truncate":
            text = text[:i]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(XML_PIECES)) + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 40)) :]
        elif op == "repeat":
            text = text[:i] + text[i : i + 60] + text[i:]
        else:
            text = text[:i] + draw(st.sampled_from(XML_PIECES)) + text[i + 1:]
    return text


@st.composite
def genotype_xml(draw, pool: Sequence[str]) -> tuple[str, str | bytes]:
    """(kind, document): a mutated serialisation of a real tree, or broken input."""
    kind = draw(st.sampled_from(["tree-mutation", "text-mutation", "truncation", "both",
                                 "random-text", "random-bytes", "pieces"]))
    xml = draw(st.sampled_from(list(pool)))
    if kind == "tree-mutation":
        doc: str | bytes = _mutate_tree(xml, draw)
    elif kind == "text-mutation":
        doc = _mutate_text(xml, draw)
    elif kind == "truncation":
        doc = xml[: draw(st.integers(0, len(xml)))]
    elif kind == "both":
        doc = _mutate_text(_mutate_tree(xml, draw), draw)
    elif kind == "random-text":
        doc = draw(st.text(max_size=400))
    elif kind == "random-bytes":
        doc = draw(st.binary(max_size=400))
    else:
        doc = "".join(draw(st.lists(st.sampled_from(XML_PIECES + NAME_VALUES), max_size=40)))
    if isinstance(doc, str) and draw(st.booleans()):
        doc = doc.encode("utf-8")
    return kind, doc


#: A TreeError must say where: a line/column, an element path, or which limit/type.
_TREE_WHERE = re.compile(r"line \d+ column \d+|^/|limit|must be str or bytes|after the root"
                         r"|unknown nonterminal|cannot be parsed")


def check_genotype(doc: str | bytes, grammar: lpcsg.Grammar) -> str:
    """'valid' or 'TreeError'; AssertionError if the loader breaks its contract."""
    try:
        tree = lpcsg.from_xml(doc, grammar)
    except lpcsg.TreeError as e:
        msg = str(e)
        assert msg and _TREE_WHERE.search(msg), f"TreeError without a location: {msg!r}"
        return "TreeError"
    # whatever loads is a whole, usable derivation tree
    lpcsg.validate(tree, grammar)
    assert lpcsg.depth(tree) <= lpcsg._tree.MAX_XML_DEPTH
    again = lpcsg.to_xml(lpcsg.from_xml(lpcsg.to_xml(tree), grammar))
    assert again == lpcsg.to_xml(tree)
    parts = lpcsg.phenotype(tree).split(";")
    assert len(parts) == 2
    for p in parts:
        lpcsg.expr.Expression.parse(p.strip())
    return "valid"


def billion_laughs(levels: int = 10, fanout: int = 10) -> str:
    ents = "".join(f'<!ENTITY lol{i} "' + (f"&lol{i - 1};" if i else "lol") * fanout + '">\n'
                   for i in range(levels))
    return (f'<?xml version="1.0"?>\n<!DOCTYPE GP [\n{ents}]>\n'
            f'<GP nt="GP" alt="0">&lol{levels - 1};</GP>')


def quadratic_blowup(n: int = 50_000) -> str:
    """One big entity referenced many times (defeats naive depth-based amplification limits)."""
    return (f'<?xml version="1.0"?>\n<!DOCTYPE GP [<!ENTITY a "{"x" * n}">]>\n'
            f'<GP nt="GP" alt="0">{"&a;" * 30}</GP>')


def external_entity(url: str, where: str = "tail") -> str:
    """A real tree whose ' ; ' separator is replaced by an external entity reading ``url``: if
    the entity were resolved (to a file holding ' ; ') the document would be a valid tree."""
    body = ('<STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM>&ext;'
            '<STM nt="STM" alt="2"><VAR nt="VAR" alt="1">segment_id</VAR></STM>')
    if where == "parameter":
        dtd = f'<!ENTITY % p SYSTEM "{url}"> %p;'
    else:
        dtd = f'<!ENTITY ext SYSTEM "{url}">'
    return f'<?xml version="1.0"?>\n<!DOCTYPE GP [{dtd}]>\n<GP nt="GP" alt="0">{body}</GP>'


def deep_nesting(n: int = 100_000, tag: str = "STM") -> str:
    return f'<{tag} nt="{tag}" alt="0">' * n + f"</{tag}>" * n


def deep_nesting_compact(n: int = 100_000) -> str:
    """Nesting without attributes, short enough (1.1 MB) to pass the character limit."""
    return "<a>" * n + "</a>" * n


# -- config YAML -------------------------------------------------------------------------------

GP_FIELDS = list(lpcsg.GPConfig.model_fields)
SNAKE_FIELDS = ["n_segments", "radius_m", "mass_kg", "joint_limit_rad", "max_torque_nm",
                "servo_gain_per_s", "friction_static", "friction_dynamic", "restitution",
                "gravity_m_s2", "dt_control_s", "n_steps", "substeps", "solver_iterations"]
TOP_FIELDS = ["gp", "snake", "scene", "scene_seed", "scene_boxes", "fitness", "damage", "seed",
              "device"]

_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 400), st.integers(-2**70, 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e3, 1e3),
    st.sampled_from(["flat", "tunnel", "pen", "moon", "lms", "canonical", "any", "forward",
                     "preceding", "ancestors", "cpu", "cuda:0", "cuda:x", "", "1", "yes", "~",
                     "1e3", "0x10", "NaN"]),
    st.text(max_size=12),
)
_values = st.recursive(_scalars, lambda v: st.lists(v, max_size=3)
                       | st.dictionaries(st.text(max_size=6), v, max_size=3), max_leaves=8)


@st.composite
def config_mapping(draw) -> dict:
    """A mapping mostly of real field names (top level, gp.*, snake.*) with random values."""
    def section(names):
        keys = st.one_of(st.sampled_from(names), st.text(min_size=1, max_size=8))
        return draw(st.dictionaries(keys, _values, max_size=5))

    doc = section(TOP_FIELDS)
    if draw(st.booleans()):
        doc["gp"] = section(GP_FIELDS) if draw(st.integers(0, 4)) else draw(_values)
    if draw(st.booleans()):
        doc["snake"] = section(SNAKE_FIELDS) if draw(st.integers(0, 4)) else draw(_values)
    return doc


YAML_PIECES = [":", " ", "\n", "  ", "- ", "{", "}", "[", "]", ",", "&a", "*a", "!!python/tuple",
               "!!str", "!!int", "!!float", "!!bool", "!!timestamp", "!!binary", "!!set", "<<: ", "? ", "|", ">", "#", "'", '"', "---", "...", "%YAML 1.1",
               "\t", "gp", "snake", "seed", "population_size", "1", "-1", ".nan", ".inf", "~",
               "\\", "\x00", "\x85", "é", "!", "@", "`"]
VALID_YAML = ("seed: 3\nscene: flat\nfitness: any\ngp:\n  population_size: 12\n  elitism: 2\n"
              "  max_generations: 4\n  variant: lms\nsnake:\n  n_steps: 20\n  radius_m: 0.05\n")


def _mutated(draw, text: str) -> str:
    """``text`` with 1-4 YAML pieces inserted or runs of up to 8 characters deleted."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        if draw(st.booleans()):
            text = text[:i] + draw(st.sampled_from(YAML_PIECES)) + text[i:]
        else:
            text = text[:i] + text[i + draw(st.integers(1, 8)):]
    return text


@st.composite
def config_document(draw) -> tuple[str, str]:
    """(kind, YAML text): a dumped mapping, a damaged valid file, YAML pieces or random text."""
    import yaml

    kind = draw(st.sampled_from(["mapping", "mutated-valid", "pieces", "random-text"]))
    if kind == "mapping":
        flow = draw(st.sampled_from([None, True, False]))
        text = yaml.safe_dump(draw(config_mapping()), default_flow_style=flow,
                              allow_unicode=draw(st.booleans()))
    elif kind == "mutated-valid":
        text = _mutated(draw, VALID_YAML)
    elif kind == "pieces":
        text = "".join(draw(st.lists(st.sampled_from(YAML_PIECES), max_size=50)))
    else:
        text = draw(st.text(max_size=300))
    return kind, text


_corner = st.one_of(st.lists(st.one_of(st.floats(-3, 3), st.floats(allow_nan=True,
                                                                 allow_infinity=True),
                                       st.integers(-5, 5), st.sampled_from(["1", "x", None])),
                              min_size=0, max_size=4), _scalars)
_xyz = st.lists(st.floats(-5, 5), min_size=3, max_size=3)
_real_box = st.builds(lambda lo, size: {"min": lo, "max": [a + b for a, b in zip(lo, size)]},
                      _xyz, st.lists(st.floats(0, 2), min_size=3, max_size=3))
_box = st.one_of(_real_box, _real_box, st.fixed_dictionaries({"min": _corner, "max": _corner}),
                 st.dictionaries(st.sampled_from(["min", "max", "colour", "size"]), _corner,
                                 max_size=3), _values)
VALID_SCENE = "boxes:\n  - {min: [0.8, -1, 0], max: [0.9, 1, 0.1]}\n  - {min: [-1, 0.1, 0], max: [1, 0.2, 0.05]}\n"


@st.composite
def scene_document(draw) -> tuple[str, str]:
    """(kind, YAML text) of a scene file: a mapping of boxes with random corners, a damaged
    valid file, YAML pieces or random text."""
    import yaml

    kind = draw(st.sampled_from(["real-boxes", "boxes", "mutated-valid", "pieces",
                                 "random-text"]))
    if kind == "real-boxes":
        text = yaml.safe_dump({"boxes": draw(st.lists(_real_box, min_size=1, max_size=6))})
    elif kind == "boxes":
        doc = {"boxes": draw(st.one_of(st.lists(_box, max_size=4), _values))}
        if draw(st.integers(0, 5)) == 0:
            doc[draw(st.text(min_size=1, max_size=6))] = draw(_values)
        text = yaml.safe_dump(doc, default_flow_style=draw(st.sampled_from([None, True, False])))
    elif kind == "mutated-valid":
        text = _mutated(draw, VALID_SCENE)
    elif kind == "pieces":
        text = "".join(draw(st.lists(st.sampled_from(YAML_PIECES + ["boxes", "min", "max"]),
                                     max_size=50)))
    else:
        text = draw(st.text(max_size=300))
    return kind, text


def check_scene(path: Path) -> str:
    """'valid' or 'ConfigError'; AssertionError if ``scene_overrides`` breaks its contract (a
    custom scene of real boxes, or a ConfigError naming the file and then a line or a field)."""
    import yaml

    from snakewarp.config import ConfigError, EvolveConfig, merge, scene_overrides

    try:
        over = scene_overrides(str(path))
    except ConfigError as e:
        msg = str(e)
        assert msg.startswith(str(path)), msg
        rest = msg[len(str(path)):]
        if re.match(r"(:\d+:\d+)?: not valid YAML", rest) or rest.startswith(
                ": a scene file is a mapping"):
            return "ConfigError"
        named = _keys(yaml.safe_load(path.read_text())) | {"boxes", "(top level)"}
        assert any(f": {k}" in rest or f"; {k}" in rest for k in named), \
            f"ConfigError names no field: {msg!r}"
        return "ConfigError"
    try:
        cfg = merge(EvolveConfig(), over)  # the boxes make a valid custom scene
    except ConfigError as e:  # unless one overlaps the snake's starting pose, which is named
        assert re.search(r"scene_boxes\.\d+ \(min .*\) overlaps segment \d+ of the snake's "
                         r"starting pose", str(e)), str(e)
        return "ConfigError"
    assert cfg.scene == "custom" and cfg.scene_boxes
    for b in cfg.scene_boxes:
        assert all(lo <= hi and abs(lo) <= 1e4 and abs(hi) <= 1e4 for lo, hi in zip(b.min, b.max))
    return "valid"


#: Explicit scalar tags whose constructors raise IndexError/KeyError/ValueError/AttributeError
#: on bad values inside PyYAML (a known bug of load_config: see test_fuzz_config_yaml.py).


def _keys(doc, depth: int = 0) -> set[str]:
    out: set[str] = set()
    if isinstance(doc, dict) and depth < 3:
        for k, v in doc.items():
            out.add(str(k))
            out |= _keys(v, depth + 1)
    return out


def check_config(path: Path) -> str:
    """'valid' or 'ConfigError'; AssertionError if load_config breaks its contract."""
    import yaml

    from snakewarp.config import ConfigError, EvolveConfig, load_config

    try:
        cfg = load_config(path)
    except ConfigError as e:
        msg = str(e)
        assert msg.startswith(str(path)), msg
        rest = msg[len(str(path)):]
        if re.match(r":\d+:\d+: not valid YAML", rest) or rest.startswith(": not valid YAML"):
            return "ConfigError"
        if rest.startswith(": expected a mapping"):
            return "ConfigError"
        data = yaml.safe_load(path.read_text())
        named = _keys(data) | {"(top level)", "gp", "snake"}
        assert any(k in rest for k in named), f"ConfigError names no field: {msg!r}"
        return "ConfigError"
    assert isinstance(cfg, EvolveConfig)
    EvolveConfig.model_validate(cfg.model_dump())  # what loaded is whole and re-validates
    return "valid"


# -- expressions -------------------------------------------------------------------------------

def overflowing_phenotypes() -> list[str]:
    """Hand-made phenotypes that overflow, divide by zero or produce NaN/inf."""
    def nest(op, x, n):
        for _ in range(n):
            x = f"({op} {x})"
        return x

    big = nest("sqr", "(+ 2.0 time)", 12)
    return [
        f"{nest('sqr', 'time', 12)} ; (/ 1.0 (- time time))",
        "(/ 1.0 0.0) ; (/ time 0.0)",
        f"(- {big} {big}) ; (* {big} 0.0)",
        f"(sin {big}) ; (cos {big})",
        f"(/ {big} {big}) ; (- {big})",
        f"(sqrt {big}) ; (sqrt (- {big}))",
        f"(* {big} {big}) ; (/ 1.0 (* {big} {big}))",
        f"(/ (sqr {big}) (sqr (sqr {big}))) ; (+ {big} (- {big}))",
        "(* 1e308 1e308) ; (- 1e308 -1e308)",
        "(/ 1e-300 1e-300) ; (sin 1e308)",
        f"{nest('sqr', '3.1416', 30)} ; {nest('-', 'segment_id', 301)}",
        f"{nest('sin', 'time', 150)} ; {nest('sqrt', '(sqr 1e200)', 100)}",
        "time ; segment_id",
        "(* 100.0 time) ; (- (* 100.0 segment_id))",
    ]


_OPS1 = ["sin", "cos", "nop", "-", "sqr", "sqrt"]
_OPS2 = ["+", "-", "*", "/"]
_atoms = st.sampled_from(["time", "segment_id", "0.0", "1.0", "2.0", "3.1416", "1e308",
                          "-1e308", "1e-308", "0.1", "-0.0"])
expressions = st.recursive(
    _atoms,
    lambda e: st.tuples(st.sampled_from(_OPS1), e).map(lambda t: f"({t[0]} {t[1]})")
    | st.tuples(st.sampled_from(_OPS2), e, e).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
    max_leaves=40,
)


def check_angles(table: np.ndarray, joint_limit_rad: float) -> None:
    assert table.dtype == np.float32
    assert np.isfinite(table).all(), "non-finite desired angle"
    assert np.abs(table).max(initial=0.0) <= np.float32(joint_limit_rad), "angle beyond limit"


def extreme_tables(pop: int, steps: int, joints: int, lim: float) -> dict[str, np.ndarray]:
    """Angle tables [pop, steps, joints, 2] at and beyond the joint limits, NaN and inf."""
    t = np.arange(steps)[:, None, None]
    j = np.arange(joints)[None, :, None]
    out = {
        "bang-bang each step": np.where(t % 2 == 0, lim, -lim),
        "bang-bang every 2 steps, joints in antiphase": np.where((t // 2 + j) % 2 == 0, lim, -lim),
        "constant +limit": np.full((steps, joints, 2), lim),
        "constant -limit": np.full((steps, joints, 2), -lim),
        "NaN": np.full((steps, joints, 2), np.nan),
        "+inf": np.full((steps, joints, 2), np.inf),
        "-inf": np.full((steps, joints, 2), -np.inf),
        "NaN / +limit alternating": np.where(t % 2 == 0, np.nan, lim),
        "+inf / -inf alternating": np.where(t % 2 == 0, np.inf, -np.inf),
        "1e30": np.full((steps, joints, 2), 1e30),
        "float32 max": np.full((steps, joints, 2), np.finfo(np.float32).max),
        "10x limit bang-bang": np.where((t + j) % 2 == 0, 10 * lim, -10 * lim),
    }
    return {k: np.broadcast_to(v, (pop, steps, joints, 2)).astype(np.float32)
            for k, v in out.items()}


ROLLOUT_FIELDS = ("com", "energy_j", "max_penetration_m", "max_joint_excess_rad", "max_speed_m_s",
                  "max_torque_ratio", "over_torque_share")


def check_rollout(r) -> None:
    for name in ROLLOUT_FIELDS:
        v = np.asarray(getattr(r, name))
        assert np.isfinite(v).all(), f"non-finite {name}"
    if r.segments is not None:
        assert np.isfinite(r.segments).all(), "non-finite segments"


# -- plain formats -----------------------------------------------------------------------------

#: Loaders able to run code on load, and eval/exec.
UNSAFE = re.compile(r"\b(pickle|cPickle|cloudpickle|dill|marshal|shelve|jsonpickle)\b"
                    r"|allow_pickle\s*=\s*True|torch\.load|yaml\.(unsafe_)?load\((?![^)]*SafeLoader)"
                    r"|yaml\.(full_load|load_all|unsafe_load)|\beval\(|\bexec\(")


def project_sources() -> list[Path]:
    return sorted(p for pkg in ("lpcsg", "snakewarp", "cli") for p in (ROOT / pkg).rglob("*.py"))


def unsafe_loader_lines(path: Path) -> list[str]:
    """Lines of ``path`` (not comments) that use a code-executing loader or eval/exec."""
    return [f"{i}: {line.strip()}" for i, line in enumerate(path.read_text().splitlines(), 1)
            if UNSAFE.search(line) and not line.lstrip().startswith("#")]


# -- run directories ---------------------------------------------------------------------------

def snapshot_sources(dst: Path) -> Path:
    """Copy lpcsg, snakewarp, cli and grammars to ``dst`` and warm Warp's kernel cache for the
    copy. CLI subprocesses run from there (``cwd=dst`` comes first on ``sys.path``), so a
    reference run and its killed twin use the same code even while others edit the tree."""
    import shutil

    for name in ("lpcsg", "snakewarp", "cli", "grammars"):
        shutil.copytree(ROOT / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    warm = ("import numpy as np, cli, lpcsg, snakewarp; from snakewarp import SnakeConfig, "
            "simulate; s = SnakeConfig(n_steps=1); simulate(np.zeros((1, 1, s.n_joints, 2), "
            "np.float32), snake=s); print(cli.__file__, lpcsg.__file__, snakewarp.__file__)")
    r = subprocess.run([sys.executable, "-c", warm], cwd=dst, env=_env(dst), capture_output=True,
                       text=True, timeout=900, check=True)
    used = r.stdout.split()[-3:]
    assert all(Path(f).is_relative_to(dst) for f in used), f"snapshot not imported: {used}"
    return dst


def _env(cwd: Path) -> dict:
    env = subprocess_env()
    env["PYTHONPATH"] = str(cwd) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def temp_files(folder: Path) -> set[str]:
    """Leftover temporary files of atomic_write (``.NAME.XXXX.tmp``), relative paths."""
    return {str(p.relative_to(folder)) for p in Path(folder).rglob(".*.tmp")}


def check_run_files(folder: Path, grammar: lpcsg.Grammar) -> int:
    """Every JSON, JSONL and XML file under ``folder`` parses (genotypes validate against the
    grammar); returns how many files were checked. Temp files are not looked at."""
    n = 0
    for p in sorted(Path(folder).rglob("*")):
        if not p.is_file() or p.name.startswith("."):
            continue
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".jsonl":
            for i, line in enumerate(p.read_text().splitlines()):
                assert line.strip(), f"{p}: empty line {i + 1}"
                json.loads(line)
            assert p.read_text().endswith("\n") or not p.read_text(), f"{p}: torn last line"
        elif p.suffix == ".xml":
            lpcsg.from_xml(p.read_text(), grammar)
        else:
            continue
        n += 1
    return n


def check_finished_run(run_dir: Path, grammar: lpcsg.Grammar) -> None:
    """A finished run's records agree with its checkpoint."""
    ckpt = json.loads((run_dir / "checkpoint.json").read_text())
    assert (run_dir / "done").exists() and ckpt["finished"]
    stats = [json.loads(x) for x in (run_dir / "stats.jsonl").read_text().splitlines()]
    assert stats == ckpt["history"]
    assert (run_dir / "best.xml").read_text() == ckpt["best_xml"]
    gens = [h["generation"] for h in ckpt["history"]]
    assert gens == list(range(len(gens)))
    assert sorted(p.name for p in (run_dir / "generations").glob("gen_*.xml")) == \
        [f"gen_{g:04d}.xml" for g in gens]
    if json.loads((run_dir / "config.json").read_text())["gp"]["variant"] == "lms":
        assert len(list((run_dir / "lms").glob("gen_*.json"))) == len(gens)
    lpcsg.from_xml(ckpt["best_xml"], grammar)


def run_dirs(out: Path) -> list[Path]:
    """The run directories under an evolve or experiment output folder."""
    if (out / "config.json").exists() or not (out / "runs").exists():
        return [out]
    return sorted(p for p in (out / "runs").iterdir() if p.is_dir())


@dataclass
class KillLog:
    """What a kill-and-resume loop did."""

    kills: int = 0
    launches: int = 0
    restarted_from_scratch: int = 0
    files_checked: int = 0
    max_temp_files: int = 0
    temp_files_seen: set[str] = field(default_factory=set)
    seconds: float = 0.0
    delays_s: list[float] = field(default_factory=list)


def timed_reference(cmd: list[str], out: Path, cwd: Path = ROOT,
                    timeout_s: float = 600.0) -> tuple[float, float]:
    """Run ``cmd`` uninterrupted as a subprocess in ``cwd``; (seconds until its first generation
    was recorded, seconds in all). The kill moments are drawn from these."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=_env(cwd), cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    first = None
    while proc.poll() is None:
        if first is None and out.exists() and any(out.rglob("stats.jsonl")):
            first = time.perf_counter() - t0
        if time.perf_counter() - t0 > timeout_s:
            proc.kill()
        time.sleep(0.01)
    total = time.perf_counter() - t0
    output = proc.stdout.read().decode(errors="replace")
    proc.stdout.close()
    assert proc.returncode == 0, f"{cmd} failed:\n{output[-3000:]}"
    return (total if first is None else first), total


def kill_delays(startup_s: float, n_kills: int, records: int,
                p_startup: float = 0.2) -> Callable[[np.random.Generator], tuple[bool, float]]:
    """Random kill moments: with probability ``p_startup`` anywhere in the start-up (imports,
    opening the run; seconds after launch, and at the launch's first record at the latest:
    :func:`kill_and_resume`), else a random number of generations after the
    process first wrote a record (a float: whole generations counted in records, the fraction
    timed), within a window sized from the reference's ``records`` so that ``n_kills`` kills
    always land before the end: a launch advances at most the window plus 2 records
    (:func:`kill_and_resume`), whatever the machine's load does to the generations' seconds.
    Returns draw(rng) -> (after_first_write, seconds or generations)."""
    window = max(records / n_kills - 3.0, 0.5)

    def draw(rng: np.random.Generator) -> tuple[bool, float]:
        if rng.random() < p_startup:
            return False, float(rng.uniform(0.02, startup_s))
        return True, float(rng.uniform(0.0, window))

    return draw


def records_written(out: Path) -> int:
    """Generations recorded under ``out``: lines of every stats.jsonl (each is rewritten whole,
    atomically, from its run's checkpoint)."""
    if not out.exists():
        return 0
    n = 0
    for p in out.rglob("stats.jsonl"):
        try:
            n += p.read_bytes().count(b"\n")
        except FileNotFoundError:  # pragma: no cover - replaced between listing and reading
            pass
    return n


def kill_and_resume(first: list[str], again: list[str], out: Path, n_kills: int,
                    rng: np.random.Generator,
                    delay: Callable[[np.random.Generator], tuple[bool, float]],
                    grammar: lpcsg.Grammar, gen_s: float,
                    fresh_if: Callable[[Path], bool] = lambda out: False,
                    cwd: Path = ROOT, timeout_s: float = 600.0) -> KillLog:
    """Start ``first``, SIGKILL it at a moment drawn by ``delay`` (see :func:`kill_delays`),
    relaunch ``again`` (or ``first`` while ``fresh_if(out)``, e.g. killed before the run
    directory held a run), ``n_kills`` times, then let the last launch finish. After every kill
    each file of ``out`` must parse. The commands run in ``cwd`` (see :func:`snapshot_sources`).
    ``gen_s``: seconds a generation takes, for the timed fraction of a kill's delay until a
    launch has shown its own.
    """
    log = KillLog()
    t0 = time.perf_counter()
    cmd = first
    while True:
        log.launches += 1
        before = records_written(out)
        proc = subprocess.Popen(cmd, env=_env(cwd), cwd=cwd, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        launched = time.perf_counter()
        if log.kills < n_kills:
            after_write, d = delay(rng)
            deadline = None if after_write else launched + d
            whole, frac = int(d), d - int(d)
            seen, last_at, gap, stop_at = before, launched, None, before + 1
            while proc.poll() is None:
                now = time.perf_counter()
                if deadline is None:
                    count = records_written(out)
                    if count > seen:  # a record: time the generations of this launch
                        gap = None if seen == before else (now - last_at) / (count - seen)
                        seen, last_at = count, now
                    if seen > before + whole:  # the first write and ``whole`` more: kill
                        # ``frac`` of a generation later, or at the next record at the latest
                        deadline = now + frac * (gen_s if gap is None else gap)
                        stop_at = seen + 1
                elif records_written(out) >= stop_at:  # the next record, or a start-up
                    break  # kill's first: a resumed launch may start faster than the reference
                if deadline is not None and now >= deadline:
                    break
                time.sleep(0.002)
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                proc.stderr.close()
                log.kills += 1
                log.delays_s.append(time.perf_counter() - launched)
                log.files_checked += check_run_files(out, grammar) if out.exists() else 0
                tmp = temp_files(out) if out.exists() else set()
                log.temp_files_seen |= tmp
                log.max_temp_files = max(log.max_temp_files, len(tmp))
                fresh = fresh_if(out)
                cmd = first if fresh else again
                log.restarted_from_scratch += fresh
                continue
        err = proc.communicate(timeout=timeout_s)[1].decode(errors="replace")
        assert proc.returncode == 0, f"{cmd} failed:\n{err[-3000:]}"
        break
    log.seconds = time.perf_counter() - t0
    return log


def evolve_cmds(out: Path, config: Path, grammar: Path = GRAMMAR) -> tuple[list[str], list[str]]:
    first = snakewarp_cmd("evolve", "--grammar", str(grammar), "--config", str(config),
                          "--out", str(out), "--plain", "--no-replay")
    return first, snakewarp_cmd("resume", str(out), "--plain", "--no-replay")


def experiment_cmd(out: Path, config: Path, runs: int = 1, grammar: Path = GRAMMAR,
                   processes: int = 1) -> list[str]:
    return snakewarp_cmd("experiment", "fig5-any", "--grammar", str(grammar), "--config",
                         str(config), "--out", str(out), "--runs", str(runs), "--plain",
                         "--resume", "--no-report", "--processes", str(processes))


def not_a_run_yet(out: Path) -> bool:
    """An evolve killed before config.json was written is started again, not resumed."""
    return not (out / "config.json").exists()


@dataclass(frozen=True)
class KillChain:
    """A reference run and its killed-and-resumed twin (see :func:`kill_chain`)."""

    log: KillLog
    ref: Path
    out: Path
    startup_s: float
    total_s: float


def kill_chain(kind: str, n_kills: int, generations: int, work: Path, rng: np.random.Generator,
               code: Path, processes: int = 1) -> KillChain:
    """Run ``kind`` ("evolve", or "experiment": fig5-any with one run per variant, its GP work
    in ``processes`` host processes) on a tiny config of ``generations`` that never reaches its
    target, once uninterrupted in ``work/<kind>-ref``, then in ``work/<kind>-killed`` SIGKILLed
    ``n_kills`` times at moments drawn from ``rng`` and resumed each time. Every launch runs the
    snapshot ``code`` (:func:`snapshot_sources`)."""
    work.mkdir(parents=True, exist_ok=True)
    bnf = code / "grammars" / "snake.bnf"
    config = write_config(work, tiny_config(max_generations=generations, target_fitness=1e9),
                          f"{kind}.json")
    ref, out = work / f"{kind}-ref", work / f"{kind}-killed"
    if kind == "evolve":
        ref_cmd, _ = evolve_cmds(ref, config, bnf)
        first, again = evolve_cmds(out, config, bnf)
        fresh = not_a_run_yet
    else:
        ref_cmd = experiment_cmd(ref, config, grammar=bnf)
        first = again = experiment_cmd(out, config, grammar=bnf, processes=processes)
        fresh = lambda out: False
    startup_s, total_s = timed_reference(ref_cmd, ref, code)
    records = records_written(ref)
    gen_s = max(total_s - startup_s, 0.05) / max(records, 1)
    log = kill_and_resume(first, again, out, n_kills, rng,
                          kill_delays(startup_s, n_kills, records), snake_grammar(),
                          gen_s, fresh_if=fresh, cwd=code)
    return KillChain(log, ref, out, startup_s, total_s)


# -- write failures ----------------------------------------------------------------------------

ERRNOS = {"ENOSPC": errno.ENOSPC, "EACCES": errno.EACCES}


def failing_atomic_write(real: Callable, match: Callable[[Path], bool], err: int,
                         on_call: int = 3) -> Callable:
    """``atomic_write`` that raises OSError(err) (with the file name) on the ``on_call``-th
    write of a file for which ``match(path)`` is true, and writes normally otherwise."""
    calls = {"n": 0}

    def write(path, data):
        path = Path(path)
        if match(path):
            calls["n"] += 1
            if calls["n"] == on_call:
                raise OSError(err, os.strerror(err), str(path))
        real(path, data)

    write.calls = calls
    return write


#: Files whose failed writes are injected, and how to recognise them.
WRITE_TARGETS: dict[str, Callable[[Path], bool]] = {
    "stats.jsonl": lambda p: p.name == "stats.jsonl",
    "generations/*.xml": lambda p: p.parent.name == "generations",
    "lms/*.json": lambda p: p.parent.name == "lms",
    "best.xml": lambda p: p.name == "best.xml",
    "checkpoint.json": lambda p: p.name == "checkpoint.json",
}


# -- memory ------------------------------------------------------------------------------------

def rss_mb() -> float:
    """Current resident set size of this process (MB), from /proc/self/status."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    import resource  # pragma: no cover - not Linux

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def long_run_memory(folder: Path, generations: int, every: int = 50, runs: int = 1,
                    device: str = "cpu") -> list[tuple[int, float]]:
    """Run a fig5-any experiment (``runs`` runs of each variant, TINY snakes, target out of
    reach) in this process for ``generations`` generations; (generation, RSS MB) each ``every``."""
    from snakewarp.config import EvolveConfig
    from snakewarp.experiment import plan_experiment, run_local

    base = EvolveConfig.model_validate(tiny_config(max_generations=generations,
                                                   target_fitness=1e12))
    specs = plan_experiment("fig5-any", folder, GRAMMAR.read_text(), runs, base,
                            {"device": device})
    samples: list[tuple[int, float]] = []

    def on_generation(run, rec):
        if run.path == Path(specs[0].path) and rec["generation"] % every == 0:
            samples.append((rec["generation"], rss_mb()))

    run_local(specs, on_generation)
    return samples


def population_search(device: str, steps: int = 20, start: int = 64,
                      max_population: int | None = None) -> list[dict]:
    """Double the population from ``start`` until ``simulate`` raises (or ``max_population``);
    one record per size tried: population, seconds, ok, error."""
    import gc

    from snakewarp import SnakeConfig, simulate

    snake = SnakeConfig(n_steps=steps)
    out = []
    pop = start
    while max_population is None or pop <= max_population:
        t0 = time.perf_counter()
        try:
            rng = np.random.default_rng(pop)
            angles = rng.uniform(-snake.joint_limit_rad, snake.joint_limit_rad,
                                 (pop, steps, snake.n_joints, 2)).astype(np.float32)
            r = simulate(angles, snake=snake, device=device)
            ok = bool(np.isfinite(r.com).all())
            out.append({"population": pop, "seconds": time.perf_counter() - t0, "ok": ok,
                        "error": None if ok else "non-finite centre of mass"})
            del r, angles
        except BaseException as e:
            if isinstance(e, KeyboardInterrupt):
                raise
            out.append({"population": pop, "seconds": time.perf_counter() - t0, "ok": False,
                        "error": f"{type(e).__name__}: {str(e)[:300]}"})
            break
        finally:
            gc.collect()
        if not out[-1]["ok"]:
            break
        pop *= 2
    return out
