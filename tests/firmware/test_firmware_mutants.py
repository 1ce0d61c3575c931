"""tools/mutate: its list parses and still applies to the sources; a mutant is applied and always restored."""

import importlib.machinery
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load():
    loader = importlib.machinery.SourceFileLoader("mutate", str(ROOT / "tools" / "mutate"))
    spec = importlib.util.spec_from_loader("mutate", loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules["mutate"] = module   # dataclasses look the module up by name
    loader.exec_module(module)
    return module


mutate = _load()

ONE = """
[[mutant]]
name = "flip"
file = "src/a.c"
original = "x >= 3"
mutated = "x > 3"
suites = ["tests/test_a.py"]
"""


def _scratch_project(root: Path, name: str, source: str, test: str) -> Path:
    """A project for tools/mutate to run on: src/NAME.py and its suite tests/test_NAME.py."""
    (root / "src").mkdir(parents=True)
    (root / "src" / f"{name}.py").write_text(source)
    (root / "tests").mkdir()
    (root / "tests" / f"test_{name}.py").write_text(test)
    return root


def test_the_shipped_list_applies_to_this_checkout():
    """Every listed original still occurs once in its file: a refactor that moves one fails here, not silently."""
    mutants = mutate.parse_list(mutate.DEFAULT_LIST.read_text())
    for m in mutants:
        mutate.check_applicable(m, ROOT)
        for suite in m.suites:
            assert (ROOT / suite.split("::")[0]).is_file(), f"{m.name}: {suite} does not exist"
    names = {m.name for m in mutants}
    for named in ("slip threshold default + 1", "hold-off default - 1", "servo clamp high 2500 -> 2499 us",
                  "reply cache seq == -> >=", "COBS decoder: a 253-byte block taken as full",
                  "cli() removed from adc_take"):
        assert named in names            # the mutants issue 14 names stay listed
    assert len({m.kind for m in mutants}) >= 6 and len(mutants) >= 24


def test_parse_reads_every_field():
    (m,) = mutate.parse_list(ONE + 'kind = "comparison flip"\npending = "no harness yet"\n')
    assert (m.name, m.file, m.original, m.mutated, m.suites, m.kind, m.pending) == (
        "flip", "src/a.c", "x >= 3", "x > 3", ("tests/test_a.py",), "comparison flip", "no harness yet")


@pytest.mark.parametrize("text, message", [
    ("[[mutant]]\nname = 'a'\n", "lacks file, original, mutated, suites"),
    (ONE + ONE, "used twice"),
    (ONE.replace('"x > 3"', '"x >= 3"'), "changes nothing"),
    (ONE.replace('["tests/test_a.py"]', "[]"), "has no suites"),
    ("", "lists no"),
    ("[[mutant]\n", "not valid TOML"),
])
def test_a_bad_list_is_refused_with_the_fix(text, message):
    with pytest.raises(mutate.MutantListError, match=message):
        mutate.parse_list(text)


def test_a_mutant_is_applied_then_restored_byte_for_byte(tmp_path):
    (m,) = mutate.parse_list(ONE)
    src = tmp_path / "src" / "a.c"
    src.parent.mkdir()
    src.write_text("int f(int x) { return x >= 3; }\n")
    with mutate.Applied(m, tmp_path) as path:
        assert path.read_text() == "int f(int x) { return x > 3; }\n"
    assert src.read_text() == "int f(int x) { return x >= 3; }\n"
    with pytest.raises(RuntimeError):           # restored even when the suites blow up
        with mutate.Applied(m, tmp_path):
            raise RuntimeError("suite crashed")
    assert src.read_text() == "int f(int x) { return x >= 3; }\n"


def test_an_original_that_is_gone_or_ambiguous_is_refused(tmp_path):
    (m,) = mutate.parse_list(ONE)
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.c").write_text("x >= 3; x >= 3;\n")
    with pytest.raises(mutate.MutantListError, match="occurs 2 times"):
        mutate.Applied(m, tmp_path)
    (tmp_path / "src" / "a.c").write_text("nothing here\n")
    with pytest.raises(mutate.MutantListError, match="occurs 0 times"):
        mutate.Applied(m, tmp_path)


def test_pytest_exit_codes_become_verdicts():
    assert [mutate.verdict(rc) for rc in (0, 1, 2, 3, 124)] == ["survived", "killed", "error (2)", "does not build", "error (124)"]


def test_a_run_kills_a_mutant_its_suite_catches_and_reports_one_it_does_not(tmp_path):
    """End to end on a scratch project: the killed mutant, the survivor, the table and the exit status."""
    _scratch_project(tmp_path, "limit", "def over(x):\n    return x >= 3\n",
                     "import sys, pathlib\nsys.path.insert(0, str(pathlib.Path(__file__).parents[1] / 'src'))\n"
                     "from limit import over\n\ndef test_three_is_over():\n    assert over(3)\n")
    listing = tmp_path / "mutants.toml"
    listing.write_text('''
[[mutant]]
name = "killed one"
file = "src/limit.py"
original = "x >= 3"
mutated = "x > 3"
suites = ["tests/test_limit.py"]

[[mutant]]
name = "surviving one"
file = "src/limit.py"
original = "x >= 3"
mutated = "x >= 2"
suites = ["tests/test_limit.py"]
''')
    results = tmp_path / "results.jsonl"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "mutate"), "--list", str(listing),
                           "--root", str(tmp_path), "--python", sys.executable, "--results", str(results)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr               # one survived
    assert "| killed one | `src/limit.py` | test_limit.py | killed |" in proc.stdout
    assert "| surviving one | `src/limit.py` | test_limit.py | survived |" in proc.stdout
    assert "1 of 2 mutants killed" in proc.stdout
    assert (tmp_path / "src" / "limit.py").read_text() == "def over(x):\n    return x >= 3\n"   # never touched
    assert len(results.read_text().splitlines()) == 2
    again = subprocess.run([sys.executable, str(ROOT / "tools" / "mutate"), "--list", str(listing),
                            "--root", str(tmp_path), "--python", sys.executable, "--results", str(results),
                            "--resume"], capture_output=True, text=True, timeout=300)
    assert "1 of 2 mutants killed" in again.stdout and len(results.read_text().splitlines()) == 2   # nothing rerun


def test_a_killed_run_leaves_the_checkout_as_it_was_and_no_scratch_copy(tmp_path):
    """SIGTERM in the middle of a suite: the tool stops it, removes its scratch copy and exits 130."""
    import os
    import signal
    import time

    project = _scratch_project(tmp_path / "project", "slow", "LIMIT = 3\n",
                               "import pathlib, time\n\ndef test_waits():\n"
                               "    pathlib.Path(__file__).parents[1].joinpath('started').write_text('x')\n"
                               "    time.sleep(120)\n")
    listing = tmp_path / "mutants.toml"
    listing.write_text(ONE.replace("src/a.c", "src/slow.py").replace('"x >= 3"', '"LIMIT = 3"')
                       .replace('"x > 3"', '"LIMIT = 4"').replace("tests/test_a.py", "tests/test_slow.py"))
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    proc = subprocess.Popen([sys.executable, str(ROOT / "tools" / "mutate"), "--list", str(listing),
                             "--root", str(project), "--python", sys.executable],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "TMPDIR": str(scratch)})
    try:
        while not any(scratch.glob("*/started")):
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and "interrupted" in err
    assert (project / "src" / "slow.py").read_text() == "LIMIT = 3\n"
    assert list(scratch.iterdir()) == []
