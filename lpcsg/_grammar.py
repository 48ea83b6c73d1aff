"""BNF grammars in PonyGE2's dialect, validated and analysed once at load time.

Dialect (as PonyGE2 reads it, so its users' files load unchanged):

* ``<nt> ::= a | b``; a rule's alternatives run on over following lines until the next
  ``<name> ::=``. The first rule's left-hand side is the start symbol.
* ``#`` starts a comment to the end of the line, except inside quotes.
* ``'...'`` and ``"..."`` are terminals; inside them ``\\``-escapes (``\\n``, ``\\t``, ``\\"``,
  ``\\'``, ``\\\\``, ``\\xNN``, ``\\uNNNN``) are decoded, so ``"|"``, ``"#"`` and ``"<"`` are
  plain terminals; ``''`` is the empty string. A quote must close on its own line.
* Unquoted text is a terminal too and is kept exactly, spaces included: ``(<op> <e>)`` derives
  ``"("``, ``<op>``, ``" "``, ``<e>``, ``")"``. Only the leading and trailing whitespace of an
  alternative is dropped. Adjacent terminal parts join into one terminal.
* An alternative that is exactly ``GE_RANGE:n`` (n a positive integer) expands to the
  alternatives ``0 | 1 | ... | n-1``.

Errors raise :class:`GrammarError` naming ``source:line:column``; nothing else is raised for
any input text. A nonterminal that cannot derive a finite string is an error (generation would
never end); an unreachable one is a :class:`GrammarWarning`.
"""

from __future__ import annotations

import heapq
import os
import re
import warnings
from dataclasses import dataclass, field
from functools import cached_property

__all__ = ["Alternative", "Grammar", "GrammarError", "GrammarWarning", "Rule"]

#: Largest n accepted in ``GE_RANGE:n`` (bigger ones are almost surely typos, and costly).
MAX_GE_RANGE = 10_000

#: Characters allowed in XML 1.0 text; terminals and names must stay inside them so that every
#: tree serialises.
_XML_BAD = re.compile("[^\u0009\u000a\u000d\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_TAG_BAD = re.compile(r"[^A-Za-z0-9_.\-]")


class GrammarError(ValueError):
    """A grammar that cannot be used; ``str()`` names ``source:line:column`` and the reason."""

    def __init__(self, message: str, source: str = "<text>", line: int = 0, column: int = 0):
        self.message, self.source, self.line, self.column = message, source, line, column
        super().__init__(f"{source}:{line}:{column}: {message}")

    def __reduce__(self):  # keep the four fields through pickling
        return (GrammarError, (self.message, self.source, self.line, self.column))


class GrammarWarning(UserWarning):
    """A grammar that loads but is probably not what its author meant (unreachable rules)."""


@dataclass(frozen=True)
class Alternative:
    """One right-hand side. ``symbols`` alternate terminals (str) and nonterminal names.

    ``lead`` is the terminal before the first nonterminal ('' if none), ``children`` the
    nonterminal names in order, ``tails[i]`` the terminal after ``children[i]`` ('' if none).
    ``min_depth`` counts the node expanded with this alternative (all-terminal -> 1);
    ``min_size`` counts nodes; ``recursive`` if some child nonterminal is recursive.
    """

    index: int
    symbols: tuple[tuple[bool, str], ...]  # (is_nonterminal, text or name)
    lead: str
    children: tuple[str, ...]
    tails: tuple[str, ...]
    line: int
    column: int
    min_depth: int = 0
    min_size: int = 0
    recursive: bool = False

    @property
    def text(self) -> str:
        """The alternative written back in BNF form (terminals quoted)."""
        return " ".join(f"<{s}>" if nt else repr(s) for nt, s in self.symbols) or "''"

    @property
    def terminals(self) -> tuple[str, ...]:
        """Terminals in order of appearance."""
        return tuple(s for nt, s in self.symbols if not nt)


@dataclass(frozen=True)
class Rule:
    """A nonterminal and its alternatives; ``multi`` is True for the paper's P_M rules."""

    name: str
    tag: str
    alternatives: tuple[Alternative, ...]
    line: int
    column: int
    min_depth: int = 0
    min_size: int = 0
    recursive: bool = False

    @property
    def multi(self) -> bool:
        return len(self.alternatives) > 1


# ----------------------------------------------------------------------------------------------
# Scanner: one left-to-right pass, no backtracking regexes, so any text is handled in linear time.

_NT, _DEF, _BAR, _QUOTED, _TEXT, _NL = range(6)
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "\\": "\\", "'": "'", '"': '"', "0": "\0",
            "a": "\a", "b": "\b", "f": "\f", "v": "\v"}


@dataclass
class _Tok:
    kind: int
    text: str
    line: int
    col: int


def _unescape(s: str) -> str:
    """Decode backslash escapes; an unknown or truncated escape stays as written."""
    if "\\" not in s:
        return s
    out, i, n = [], 0, len(s)
    while i < n:
        c = s[i]
        if c != "\\" or i + 1 >= n:
            out.append(c)
            i += 1
            continue
        e = s[i + 1]
        if e in _ESCAPES:
            out.append(_ESCAPES[e])
            i += 2
        elif e in "xuU":
            width = {"x": 2, "u": 4, "U": 8}[e]
            digits = s[i + 2:i + 2 + width]
            if len(digits) == width and all(d in "0123456789abcdefABCDEF" for d in digits):
                code = int(digits, 16)
                if code <= 0x10FFFF:
                    out.append(chr(code))
                    i += 2 + width
                    continue
            out.append(c)
            i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _scan(text: str, source: str) -> list[_Tok]:
    toks: list[_Tok] = []
    i, n, line, line_start = 0, len(text), 1, 0
    text_start = -1

    def flush_text(end: int) -> None:
        nonlocal text_start
        if text_start >= 0:
            toks.append(_Tok(_TEXT, text[text_start:end], line, text_start - line_start + 1))
            text_start = -1

    while i < n:
        c = text[i]
        if c == "\n" or c == "\r":
            flush_text(i)
            j = i + 1 if not (c == "\r" and i + 1 < n and text[i + 1] == "\n") else i + 2
            toks.append(_Tok(_NL, "\n", line, i - line_start + 1))
            line += 1
            i = line_start = j
        elif c == "#":
            flush_text(i)
            while i < n and text[i] not in "\r\n":
                i += 1
        elif c == "|":
            flush_text(i)
            toks.append(_Tok(_BAR, c, line, i - line_start + 1))
            i += 1
        elif c == '"' or c == "'":
            flush_text(i)
            j = i + 1
            while j < n and text[j] != c and text[j] not in "\r\n":
                j += 2 if text[j] == "\\" and j + 1 < n and text[j + 1] not in "\r\n" else 1
            if j >= n or text[j] != c:
                raise GrammarError(f"unclosed quote {c}", source, line, i - line_start + 1)
            toks.append(_Tok(_QUOTED, _unescape(text[i + 1:j]), line, i - line_start + 1))
            i = j + 1
        elif c == "<":
            j = i + 1
            while j < n and text[j] not in ">|" and not text[j].isspace():
                j += 1
            if j < n and text[j] == ">" and j > i + 1:
                flush_text(i)
                toks.append(_Tok(_NT, text[i + 1:j], line, i - line_start + 1))
                i = j + 1
            else:  # a lone '<' is a terminal, as in PonyGE2
                if text_start < 0:
                    text_start = i
                i += 1
        elif c == ":" and text.startswith("::=", i) and _defines(toks, text, text_start, i):
            text_start = -1  # spaces between the nonterminal and '::=' are layout
            toks.append(_Tok(_DEF, "::=", line, i - line_start + 1))
            i += 3
        else:
            if text_start < 0:
                text_start = i
            i += 1
    flush_text(n)
    return toks


def _defines(toks: list[_Tok], text: str, text_start: int, i: int) -> bool:
    """'::=' defines a rule only right after a nonterminal (spaces between allowed)."""
    if not toks or toks[-1].kind != _NT:
        return False
    return text_start < 0 or text[text_start:i].strip(" \t") == ""


# ----------------------------------------------------------------------------------------------


@dataclass
class _RawAlt:
    parts: list[_Tok] = field(default_factory=list)


class Grammar:
    """A validated context-free grammar with its analysis (min depths, recursion, P_S / P_M).

    Build with :meth:`from_file` or :meth:`from_text`. ``rules`` maps nonterminal names
    (without angle brackets) to :class:`Rule`; ``start`` is the start symbol's name.
    """

    def __init__(self, rules: dict[str, Rule], start: str, source: str, text: str):
        self.rules = rules
        self.start = start
        self.source = source
        self.text = text
        self.by_tag = {r.tag: r for r in rules.values()}

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Grammar:
        """Read a BNF file (UTF-8)."""
        source = os.fspath(path)
        try:
            with open(source, "rb") as f:
                data = f.read()
        except OSError as e:
            raise GrammarError(f"cannot read grammar file ({e.strerror or e})", source) from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:
            line = data[:e.start].count(b"\n") + 1
            col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
            raise GrammarError("not valid UTF-8", source, line, col) from None
        return cls.from_text(text, source=source)

    @classmethod
    def from_text(cls, text: str, source: str = "<text>") -> Grammar:
        """Parse BNF text; ``source`` names it in error messages."""
        if not isinstance(text, str):
            raise GrammarError(f"grammar text must be str, got {type(text).__name__}", source)
        text = text.removeprefix("\ufeff")
        try:
            return cls._build(text, source)
        except GrammarError:
            raise
        except RecursionError:  # cannot happen with the iterative analysis; kept as a guard
            raise GrammarError("grammar too deeply nested", source) from None

    @classmethod
    def _build(cls, text: str, source: str) -> Grammar:
        toks = _scan(text, source)
        raw: list[tuple[_Tok, list[_RawAlt]]] = []
        k = 0
        while k < len(toks):
            t = toks[k]
            if t.kind == _NT and k + 1 < len(toks) and toks[k + 1].kind == _DEF:
                raw.append((t, [_RawAlt()]))
                k += 2
                continue
            if t.kind == _DEF:  # unreachable: '::=' only tokenises after a nonterminal
                raise GrammarError("'::=' without a nonterminal before it", source, t.line, t.col)
            if not raw:
                if t.kind == _NL or (t.kind == _TEXT and not t.text.strip()):
                    k += 1
                    continue
                raise GrammarError("text before the first rule '<name> ::= ...'", source,
                                   t.line, t.col)
            alts = raw[-1][1]
            if t.kind == _BAR:
                alts.append(_RawAlt())
            else:
                alts[-1].parts.append(t)
            k += 1
        if not raw:
            raise GrammarError("no rules (expected '<name> ::= ...')", source, 1, 1)

        rules_raw: dict[str, tuple[_Tok, list[Alternative]]] = {}
        for lhs, alts in raw:
            _check_name(lhs, source)
            if lhs.text in rules_raw:
                first = rules_raw[lhs.text][0]
                raise GrammarError(f"duplicate rule <{lhs.text}> (first defined at line "
                                   f"{first.line})", source, lhs.line, lhs.col)
            built: list[Alternative] = []
            for ra in alts:
                built.extend(_alternatives(ra, lhs, source, len(built)))
            rules_raw[lhs.text] = (lhs, built)

        for name, (lhs, alts) in rules_raw.items():
            for a in alts:
                for is_nt, s in a.symbols:
                    if is_nt and s not in rules_raw:
                        line, col = _symbol_pos(a, s)
                        raise GrammarError(f"undefined nonterminal <{s}> in rule <{name}>",
                                           source, line, col)
        return cls._analyse(rules_raw, raw[0][0].text, source, text)

    @classmethod
    def _analyse(cls, rules_raw, start: str, source: str, text: str) -> Grammar:
        alts_of = {n: alts for n, (_, alts) in rules_raw.items()}
        depth = _knuth(alts_of, lambda vs: 1 + max(vs, default=0))
        size = _knuth(alts_of, lambda vs: min(1 + sum(vs), 1 << 62))  # no bigint blow-up
        for n, (lhs, _) in rules_raw.items():
            if n not in depth:
                raise GrammarError(f"<{n}> can never derive a finite string (every alternative "
                                   f"needs <{n}> or another such rule again)",
                                   source, lhs.line, lhs.col)
        graph = {n: sorted({c for a in alts for c in a.children}) for n, alts in alts_of.items()}
        recursive = _recursive(graph)
        reachable, stack = {start}, [start]
        while stack:
            for m in graph[stack.pop()]:
                if m not in reachable:
                    reachable.add(m)
                    stack.append(m)
        for n, (lhs, _) in rules_raw.items():
            if n not in reachable:
                warnings.warn(GrammarWarning(f"{source}:{lhs.line}:{lhs.col}: <{n}> is not "
                                             f"reachable from the start symbol <{start}>"),
                              stacklevel=4)
        tags, used = {}, set()
        for n in rules_raw:
            base = _TAG_BAD.sub("_", n)
            if not (base[:1].isalpha() or base[:1] == "_") or base.lower().startswith("xml"):
                base = "_" + base
            tag, k = base, 2
            while tag in used:
                tag, k = f"{base}_{k}", k + 1
            used.add(tag)
            tags[n] = tag
        rules = {}
        for n, (lhs, alts) in rules_raw.items():
            done = tuple(
                Alternative(a.index, a.symbols, a.lead, a.children, a.tails, a.line, a.column,
                            int(1 + max((depth[c] for c in a.children), default=0)),
                            int(min(1 + sum(size[c] for c in a.children), 1 << 62)),
                            any(recursive[c] for c in a.children))
                for a in alts)
            rules[n] = Rule(n, tags[n], done, lhs.line, lhs.col, int(depth[n]), int(size[n]),
                            recursive[n])
        return cls(rules, start, source, text)

    # -- analysis -----------------------------------------------------------------------------
    @cached_property
    def p_s(self) -> frozenset[str]:
        """Names of rules with a single alternative (the paper's P_S)."""
        return frozenset(n for n, r in self.rules.items() if not r.multi)

    @cached_property
    def p_m(self) -> frozenset[str]:
        """Names of rules with several alternatives (the paper's P_M)."""
        return frozenset(n for n, r in self.rules.items() if r.multi)

    @property
    def recursive(self) -> frozenset[str]:
        """Names of rules that can derive themselves."""
        return frozenset(n for n, r in self.rules.items() if r.recursive)

    @property
    def start_rule(self) -> Rule:
        return self.rules[self.start]

    def min_depth(self, name: str | None = None) -> int:
        """Min derivation depth (nodes on the longest path) of a nonterminal (default: start)."""
        return self.rules[self.start if name is None else name].min_depth

    def __repr__(self) -> str:
        return f"Grammar({self.source!r}, start=<{self.start}>, {len(self.rules)} rules)"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Grammar):
            return NotImplemented
        return self.start == other.start and self.signature == other.signature

    def __hash__(self) -> int:
        return hash(self.signature)

    @cached_property
    def signature(self) -> tuple:
        """The grammar's content (rules and symbols), independent of formatting and source."""
        return tuple((n, tuple(a.symbols for a in r.alternatives)) for n, r in self.rules.items())

    def to_bnf(self) -> str:
        """The grammar written back as BNF that :meth:`from_text` reads to an equal grammar."""
        lines = []
        for n, r in self.rules.items():
            alts = []
            for a in r.alternatives:
                # no spaces between symbols: unquoted spaces would be terminals
                alts.append("".join(f"<{s}>" if nt else _quote(s) for nt, s in a.symbols)
                            or "''")
            lines.append(f"<{n}> ::= " + " | ".join(alts))
        return "\n".join(lines) + "\n"


def _knuth(alts_of: dict[str, list[Alternative]], combine) -> dict[str, int]:
    """Least value per nonterminal of a monotone ``combine`` (max+1 or sum+1) over its
    alternatives' children (Knuth's generalisation of Dijkstra); O(E log V). Nonterminals
    that derive no finite string are absent."""
    uses: dict[str, list[tuple[str, int]]] = {n: [] for n in alts_of}
    missing: dict[tuple[str, int], int] = {}
    heap: list[tuple[int, int, str]] = []
    order = {n: i for i, n in enumerate(alts_of)}
    for n, alts in alts_of.items():
        for k, a in enumerate(alts):
            missing[(n, k)] = len(a.children)
            for c in a.children:
                uses[c].append((n, k))
            if not a.children:
                heapq.heappush(heap, (combine([]), order[n], n))
    final: dict[str, int] = {}
    while heap:
        v, _, n = heapq.heappop(heap)
        if n in final:
            continue
        final[n] = v
        for m, k in uses[n]:
            missing[(m, k)] -= 1
            if missing[(m, k)] == 0 and m not in final:
                vals = [final[c] for c in alts_of[m][k].children]
                heapq.heappush(heap, (combine(vals), order[m], m))
    return final


def _recursive(graph: dict[str, list[str]]) -> dict[str, bool]:
    """Nonterminals on a cycle (iterative Tarjan SCC, no recursion limit to hit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    out = {n: False for n in graph}
    counter = 0
    for root, succ in graph.items():
        if root in index:
            continue
        work = [(root, iter(succ))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph[w])))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in graph[v]:
                    for w in comp:
                        out[w] = True
    return out


def _quote(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r")
    return f'"{out}"'


def _check_name(t: _Tok, source: str) -> None:
    if _XML_BAD.search(t.text):
        raise GrammarError(f"nonterminal name <{t.text!r}> has a character not allowed in XML",
                           source, t.line, t.col)


def _symbol_pos(a: Alternative, name: str) -> tuple[int, int]:
    for tok in getattr(a, "_toks", ()):
        if tok.kind == _NT and tok.text == name:
            return tok.line, tok.col
    return a.line, a.column


def _alternatives(ra: _RawAlt, lhs: _Tok, source: str, first_index: int) -> list[Alternative]:
    parts = ra.parts
    # Drop leading/trailing unquoted whitespace and line breaks (PonyGE2 strips each
    # alternative); inside, a line break with the spaces around it becomes '\n'.
    lo, hi = 0, len(parts)
    while lo < hi and (parts[lo].kind == _NL or (parts[lo].kind == _TEXT
                                                  and not parts[lo].text.strip())):
        lo += 1
    while hi > lo and (parts[hi - 1].kind == _NL or (parts[hi - 1].kind == _TEXT
                                                      and not parts[hi - 1].text.strip())):
        hi -= 1
    parts = parts[lo:hi]
    if not parts:
        pos = ra.parts[0] if ra.parts else lhs
        raise GrammarError(f"empty alternative in rule <{lhs.text}> (write '' for the empty "
                           f"string)", source, pos.line, pos.col)
    first = parts[0]
    if first.kind == _TEXT:  # point at the first visible character
        shift = len(first.text) - len(first.text.lstrip(" \t"))
        first = _Tok(first.kind, first.text, first.line, first.col + shift)
    if first.kind == _TEXT and first.text.lstrip().startswith("GE_RANGE:"):
        if len(parts) != 1:
            raise GrammarError("GE_RANGE:n must be the whole alternative", source, first.line,
                               first.col)
        arg = first.text.strip()[len("GE_RANGE:"):].strip()
        if not arg.isdigit() or not arg.isascii() or not 0 < int(arg) <= MAX_GE_RANGE:
            raise GrammarError(f"bad GE_RANGE:{arg} (needs an integer 1..{MAX_GE_RANGE})",
                               source, first.line, first.col)
        return [_make_alt([(False, str(v))], first_index + v, first, source)
                for v in range(int(arg))]
    symbols: list[tuple[bool, str]] = []
    pending: list[str] | None = None
    for k, p in enumerate(parts):
        if p.kind == _NT:
            if pending is not None:
                symbols.append((False, "".join(pending)))
                pending = None
            _check_name(p, source)
            symbols.append((True, p.text))
            continue
        if p.kind == _TEXT:
            s = p.text
            if k == 0:
                s = s.lstrip(" \t")
            if k == len(parts) - 1:
                s = s.rstrip(" \t")
            # Spaces next to a line break belong to the layout, not the terminal.
            if k + 1 < len(parts) and parts[k + 1].kind == _NL:
                s = s.rstrip(" \t")
            if k > 0 and parts[k - 1].kind == _NL:
                s = s.lstrip(" \t")
            s = _unescape(s)
        elif p.kind == _NL:
            s = "\n"
        else:
            s = p.text
        if _XML_BAD.search(s):
            raise GrammarError(f"terminal {s!r} has a character not allowed in XML", source,
                               p.line, p.col)
        pending = [s] if pending is None else pending + [s]
    if pending is not None:
        symbols.append((False, "".join(pending)))
    alt = _make_alt(symbols, first_index, first, source)
    object.__setattr__(alt, "_toks", tuple(parts))
    return [alt]


def _make_alt(symbols, index: int, pos: _Tok, source: str) -> Alternative:
    lead, children, tails = "", [], []
    for is_nt, s in symbols:
        if is_nt:
            children.append(s)
            tails.append("")
        elif children:
            tails[-1] = s
        else:
            lead = s
    return Alternative(index, tuple(symbols), lead, tuple(children), tuple(tails), pos.line,
                       pos.col)
