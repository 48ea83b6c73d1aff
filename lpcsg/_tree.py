"""Derivation trees as lxml element trees (the paper's DOM genotypes, Section 2.2.5).

One element per expanded nonterminal: its tag is the rule's sanitised name (``Rule.tag``,
unique per grammar), attribute ``nt`` the original name and ``alt`` the index of the chosen
alternative. Terminals are the element's ``text`` (before the first child) and each child's
``tail`` (after it), so ``phenotype`` is lxml's C-level ``itertext`` and the serialised XML
reads like the program. Trees are treated as immutable values: operators copy before changing.
"""

from __future__ import annotations

from lxml import etree

from lpcsg._grammar import Grammar

__all__ = [
    "TreeError",
    "depth",
    "from_xml",
    "node_depth",
    "nodes",
    "phenotype",
    "size",
    "subtree_height",
    "to_xml",
    "validate",
]

#: Default caps on untrusted genotype XML (characters; element nesting).
MAX_XML_CHARS = 2_000_000
MAX_XML_DEPTH = 200

_count = etree.XPath("count(descendant-or-self::*)")
_tostring = etree.tostring


class TreeError(ValueError):
    """A genotype that is not a derivation tree of the grammar (or breaks a limit)."""


def phenotype(tree: etree._Element) -> str:
    """The derived string (terminals in order)."""
    return _tostring(tree, method="text", encoding="unicode", with_tail=False)


def clone(tree: etree._Element) -> etree._Element:
    """A deep copy of a (sub)tree, without its tail (C-level, faster than copy.deepcopy)."""
    c = tree.__copy__()
    c.tail = None
    return c


def to_xml(tree: etree._Element) -> str:
    """Flat XML text of a tree; :func:`from_xml` reads it back to an equal tree."""
    return etree.tostring(tree, encoding="unicode", with_tail=False)


def size(tree: etree._Element) -> int:
    """Number of nonterminal nodes (elements)."""
    return int(_count(tree))


def depth(tree: etree._Element) -> int:
    """Nodes on the longest root-to-leaf path (a tree of one all-terminal node has depth 1)."""
    best = 0
    stack = [(tree, 1)]
    while stack:
        e, d = stack.pop()
        best = max(best, d)
        if len(e):
            stack.extend((c, d + 1) for c in e)
    return best


subtree_height = depth


def node_depth(node: etree._Element) -> int:
    """Depth of ``node`` in its tree (the root is 1)."""
    return 1 + sum(1 for _ in node.iterancestors())


def nodes(tree: etree._Element) -> list[etree._Element]:
    """All nodes in preorder (document order)."""
    return list(tree.iter())


def from_xml(text: str | bytes, grammar: Grammar, *, max_depth: int | None = None,
             max_size: int | None = None, max_chars: int = MAX_XML_CHARS,
             nonterminal: str | None = None) -> etree._Element:
    """Parse untrusted genotype XML and check it against ``grammar``.

    No entities, DTDs or network; documents longer than ``max_chars`` or nested deeper than
    ``min(max_depth, MAX_XML_DEPTH)`` are refused. ``nonterminal`` (default: the start symbol)
    is the root's nonterminal. Raises :class:`TreeError` naming the problem.
    """
    if isinstance(text, str):
        n = len(text)
        try:
            data = text.encode("utf-8")
        except UnicodeEncodeError as e:
            raise TreeError(f"genotype XML character {e.start}: {e.reason}") from None
    elif isinstance(text, (bytes, bytearray)):
        n = len(text)
        data = bytes(text)
    else:
        raise TreeError(f"genotype XML must be str or bytes, got {type(text).__name__}")
    if n > max_chars:
        raise TreeError(f"genotype XML has {n} characters, more than the limit {max_chars}")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False,
                             remove_comments=True, remove_pis=True, load_dtd=False,
                             dtd_validation=False, remove_blank_text=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as e:
        line, col = getattr(e, "position", (0, 0))
        raise TreeError(f"genotype XML line {line} column {col}: {e.msg}") from None
    except ValueError as e:  # e.g. an encoding declaration lxml refuses
        raise TreeError(f"genotype XML cannot be parsed: {e}") from None
    limit = MAX_XML_DEPTH if max_depth is None else min(max_depth, MAX_XML_DEPTH)
    d = depth(root)
    if d > limit:
        raise TreeError(f"genotype tree depth {d} exceeds the limit {limit}")
    validate(root, grammar, nonterminal=nonterminal)
    if max_size is not None and size(root) > max_size:
        raise TreeError(f"genotype tree has {size(root)} nodes, more than the limit {max_size}")
    return root


def validate(tree: etree._Element, grammar: Grammar, *, nonterminal: str | None = None) -> None:
    """Raise :class:`TreeError` unless ``tree`` is a derivation of ``grammar``.

    Checks each element's tag, ``nt`` and ``alt`` attributes, its children's nonterminals and
    the terminal text around them. The error names the element by its path (``/GP/STM[2]``).
    """
    by_tag = grammar.by_tag
    want = grammar.start if nonterminal is None else nonterminal
    if want not in grammar.rules:
        raise TreeError(f"unknown nonterminal <{want}>")
    if tree.tail:
        raise TreeError(f"text {tree.tail[:40]!r} after the root element")
    stack = [(tree, want)]
    while stack:
        e, expected = stack.pop()
        tag = e.tag
        if not isinstance(tag, str):
            raise TreeError(f"{_where(e)}: unexpected {type(e).__name__} node in a genotype")
        rule = by_tag.get(tag)
        if rule is None:
            raise TreeError(f"{_where(e)}: tag <{tag}> is not a nonterminal of the grammar")
        if rule.name != expected:
            raise TreeError(f"{_where(e)}: expected <{expected}>, found <{rule.name}>")
        attrib = e.attrib
        if attrib.get("nt") != rule.name:
            raise TreeError(f"{_where(e)}: attribute nt={attrib.get('nt')!r}, "
                            f"expected {rule.name!r}")
        if len(attrib) != 2 or "alt" not in attrib:
            raise TreeError(f"{_where(e)}: attributes must be exactly nt and alt, got "
                            f"{sorted(attrib.keys())}")
        a = attrib["alt"]
        if not (a.isascii() and a.isdigit()) or int(a) >= len(rule.alternatives) or (
                len(a) > 1 and a[0] == "0"):
            raise TreeError(f"{_where(e)}: alt={a!r} is not an alternative of <{rule.name}> "
                            f"(0..{len(rule.alternatives) - 1})")
        alt = rule.alternatives[int(a)]
        if (e.text or "") != alt.lead:
            raise TreeError(f"{_where(e)}: text {(e.text or '')!r}, expected {alt.lead!r} for "
                            f"<{rule.name}> ::= {alt.text}")
        children = list(e)
        if len(children) != len(alt.children):
            raise TreeError(f"{_where(e)}: {len(children)} children, <{rule.name}> ::= "
                            f"{alt.text} needs {len(alt.children)}")
        for c, name, tail in zip(children, alt.children, alt.tails):
            if (c.tail or "") != tail:
                raise TreeError(f"{_where(c)}: tail {(c.tail or '')!r}, expected {tail!r} for "
                                f"<{rule.name}> ::= {alt.text}")
            stack.append((c, name))


def _where(e) -> str:
    try:
        return e.getroottree().getpath(e)
    except (ValueError, TypeError):
        return "?"
