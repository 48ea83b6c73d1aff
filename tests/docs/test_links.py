"""The documents' references resolve: every relative Markdown link and every `docs/results/...`
path that the READMEs and the results' notes name is a file or folder of the checkout."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = sorted(
    [ROOT / "README.md", ROOT / "snakewarp/physics/README.md"]
    + list((ROOT / "docs").glob("*.md"))
    + list((ROOT / "docs/results").glob("*/README.md"))
)
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")  # [text](target) or [text](target#anchor)
RESULTS = re.compile(r"`(docs/results/[A-Za-z0-9._-]+)")  # a results folder named in code style


def references(doc: Path) -> list[tuple[int, str, Path]]:
    """(line, as written, the path it names) for each reference of ``doc``."""
    out = []
    for number, line in enumerate(doc.read_text().splitlines(), 1):
        for target in LINK.findall(line):
            if "://" not in target and not target.startswith("mailto:"):
                out.append((number, target, doc.parent / target))
        for folder in RESULTS.findall(line):
            out.append((number, folder, ROOT / folder))
    return out


@pytest.mark.parametrize("doc", DOCUMENTS, ids=lambda d: str(d.relative_to(ROOT)))
def test_every_reference_of_a_document_resolves(doc):
    missing = [f"{doc.relative_to(ROOT)}:{n}: {written}"
               for n, written, path in references(doc) if not path.exists()]
    assert not missing, "references to nothing:\n" + "\n".join(missing)


def test_the_reference_check_sees_links_and_results_folders(tmp_path):
    doc = tmp_path / "note.md"
    doc.write_text("[a](there.md) and `docs/results/no-such-folder` and [b](https://x.org)\n")
    found = [(n, written) for n, written, _ in references(doc)]
    assert found == [(1, "there.md"), (1, "docs/results/no-such-folder")]
