"""Nothing the tool reads back can run code: run records are JSON/XML/BNF text, configs go
through a safe YAML loader, and no module uses a code-executing loader or eval."""

from __future__ import annotations

import pytest
from hardkit import ROOT, UNSAFE, project_sources, unsafe_loader_lines

SOURCES = project_sources()


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_code_executing_loader(path):
    hits = unsafe_loader_lines(path)
    assert not hits, f"{path.relative_to(ROOT)} uses a loader that can run code: {hits}"


def test_the_pattern_catches_what_it_should():
    for bad in ("pickle.load(f)", "np.load(p, allow_pickle=True)", "yaml.load(text)",
                "yaml.unsafe_load(s)", "eval(expr)", "torch.load(p)"):
        assert UNSAFE.search(bad), bad
    for good in ("yaml.safe_load(text)", "json.loads(s)", "np.load(p)",
                 "yaml.load(text, Loader=yaml.SafeLoader)", "evaluate(env)"):
        assert not UNSAFE.search(good), good


def test_a_run_directory_holds_only_plain_text(tmp_path):
    from hardkit import tiny_config, write_config
    from typer.testing import CliRunner

    from cli.app import app

    config = write_config(tmp_path, tiny_config(max_generations=1))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["evolve", "--config", str(config), "--out", str(out),
                                 "--plain", "--no-replay"])
    assert r.exit_code == 0, r.output
    suffixes = {p.suffix for p in out.rglob("*") if p.is_file()}
    assert suffixes <= {".json", ".jsonl", ".xml", ".bnf", ""}, suffixes
    for p in out.rglob("*"):
        if p.is_file():
            p.read_text(encoding="utf-8")  # text, not a binary serialisation
