"""bench/registers.py reads ptxas's report, lowering the PTX version an older ptxas rejects."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

from bench.registers import find_ptxas, ptxas_counts  # noqa: E402

#: a stand-in for ptxas 13.0: rejects PTX newer than 9.0 as the real one does, else reports
FAKE_PTXAS = f"""#!{sys.executable}
import sys
ptx = open(sys.argv[-1]).read()
if ".version 9.4" in ptx:
    print("ptxas x.ptx, line 9; fatal   : Unsupported .version 9.4; current version is '9.0'")
    sys.exit(255)
print("ptxas info    : Compiling entry function 'simulate_snakes_1' for 'sm_90'")
print("ptxas info    : Function properties for simulate_snakes_1")
print("    824 bytes stack frame, 1148 bytes spill stores, 1200 bytes spill loads")
print("ptxas info    : Used 255 registers, used 0 barriers, 824 bytes cumulative stack size")
"""


@pytest.fixture
def fake_ptxas(tmp_path: Path) -> str:
    exe = tmp_path / "ptxas"
    exe.write_text(FAKE_PTXAS)
    exe.chmod(0o755)
    return str(exe)


@pytest.mark.parametrize("version", ["9.0", "9.4"])
def test_the_counts_of_the_entry_are_read_and_a_newer_ptx_is_lowered(tmp_path, fake_ptxas,
                                                                      version):
    ptx = tmp_path / "k.ptx"
    ptx.write_text(f"//\n.version {version}\n.target sm_90\n.visible .entry simulate_snakes_1(\n")
    counts = ptxas_counts(fake_ptxas, ptx, 90)
    assert counts == {"registers": 255, "spill_stores": 1148, "spill_loads": 1200, "stack": 824}
    lowered = ptx.with_suffix(".lowered.ptx")
    assert lowered.exists() == (version == "9.4")
    if lowered.exists():
        assert ".version 9.0\n" in lowered.read_text()


def test_a_ptxas_failure_names_the_file(tmp_path):
    bad = tmp_path / "fails"
    bad.write_text(f"#!{sys.executable}\nimport sys\nprint('ptxas fatal : bad')\nsys.exit(1)\n")
    bad.chmod(0o755)
    ptx = tmp_path / "k.ptx"
    ptx.write_text(".version 9.0\n")
    with pytest.raises(SystemExit, match="ptxas failed on .*k.ptx"):
        ptxas_counts(str(bad), ptx, 90)


def test_the_given_ptxas_comes_first(fake_ptxas):
    assert find_ptxas(fake_ptxas) == fake_ptxas
