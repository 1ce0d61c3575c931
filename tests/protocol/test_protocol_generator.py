"""tools/gen-protocol: the schema hash, the checks it makes on the definition, and --check."""

import importlib.machinery
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load_generator():
    loader = importlib.machinery.SourceFileLoader("gen_protocol", str(ROOT / "tools" / "gen-protocol"))
    spec = importlib.util.spec_from_loader("gen_protocol", loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


gen = load_generator()
DEFINITION = (ROOT / "protocol" / "gripsense.toml").read_text()


def load_text(tmp_path, text):
    p = tmp_path / "def.toml"
    p.write_text(text)
    return gen.load(p)


def test_python_tables_carry_the_hash_of_the_definition():
    from gripsense.protocol import generated as g
    assert gen.load()["schema_hash"] == g.SCHEMA_HASH


def test_doc_changes_keep_the_hash_and_layout_changes_change_it(tmp_path):
    base = load_text(tmp_path, DEFINITION)["schema_hash"]
    doc_only = DEFINITION.replace('doc = "Keeps the host_lost timer from firing."', 'doc = "Reworded."')
    assert load_text(tmp_path, doc_only)["schema_hash"] == base
    widened = DEFINITION.replace('["pulse_us", "u16", "us"', '["pulse_us", "u32", "us"')
    assert load_text(tmp_path, widened)["schema_hash"] != base


@pytest.mark.parametrize("edit, match", [
    (("id = 0x02\n", "id = 0x01\n"), "duplicate id"),
    (('["pulse_us", "u16"', '["pulse_us", "u17"'), "unknown type"),
    (("default = 400\n", "default = 40\n"), "outside"),
    (('fields = [["level", "LogLevel", "", ""], ["text", "text[100]", "", "UTF-8"]]',
      'fields = [["text", "text[100]", "", "UTF-8"], ["level", "LogLevel", "", ""]]'), "last field"),
    (('fields = [["level", "LogLevel", "", ""], ["text", "text[100]", "", "UTF-8"]]',
      'fields = [["level", "LogLevel", "", ""], ["text", "text[200]", "", "UTF-8"]]'), "exceeds max_payload"),
])
def test_bad_definitions_are_refused_with_the_place_named(tmp_path, edit, match):
    with pytest.raises(gen.SchemaError, match=match):
        load_text(tmp_path, DEFINITION.replace(*edit, 1))


def test_check_reports_a_stale_file(tmp_path):
    copy = tmp_path / "repo"
    for part in ("tools", "protocol", "firmware/core", "host/gripsense/protocol"):
        shutil.copytree(ROOT / part, copy / part, dirs_exist_ok=True)
    tool = copy / "tools" / "gen-protocol"
    assert subprocess.run([sys.executable, str(tool), "--check"]).returncode == 0
    header = copy / "firmware" / "core" / "gs_protocol.h"
    header.write_text(header.read_text() + "/* hand edit */\n")
    r = subprocess.run([sys.executable, str(tool), "--check"], capture_output=True, text=True)
    assert r.returncode == 1 and "firmware/core/gs_protocol.h" in r.stderr
    assert subprocess.run([sys.executable, str(tool)], capture_output=True).returncode == 0
    assert subprocess.run([sys.executable, str(tool), "--check"]).returncode == 0
