"""The generated C codec, compiled natively with sanitizers, round-trips every golden vector byte-exact."""

import shutil
import subprocess
from pathlib import Path

import pytest
from cobs import cobs

from gripsense.protocol import generated as g

from vectors import load_vectors

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "firmware" / "core"


@pytest.fixture(scope="module")
def codec_binary(tmp_path_factory) -> Path:
    cc = shutil.which("clang") or shutil.which("gcc")
    assert cc, "a C compiler is required (tools/setup.sh installs clang)"
    exe = tmp_path_factory.mktemp("c") / "roundtrip"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", f"-I{CORE}", str(CORE / "gs_protocol.c"),
                    str(Path(__file__).with_name("c_codec_roundtrip.c")), "-o", str(exe)], check=True)
    return exe


def run(exe: Path, lines: list[str]) -> list[str]:
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    return r.stdout.splitlines()


def test_every_vector_payload_round_trips_through_the_c_codec(codec_binary):
    vectors = load_vectors()
    lines = []
    for v in vectors:
        body = cobs.decode(bytes.fromhex(v["frame_hex"])[:-1])
        lines.append(f"{body[0]:02x} {body[3:-2].hex() or '-'}")
    out = run(codec_binary, lines)
    assert out == [line.split()[1] for line in lines]


def test_c_codec_rejects_wrong_lengths_and_unknown_ids(codec_binary):
    cfg = g.MESSAGES["config_set"].id
    log = g.MESSAGES["log"].id
    out = run(codec_binary, [f"{cfg:02x} 0102", f"{cfg:02x} 010203040506", "7f -",
                             f"{log:02x} -", f"{log:02x} 01" + "41" * 101])
    assert out == ["ERR -1", "ERR -1", "ERR -2", "ERR -1", "ERR -1"]


def test_generated_files_are_current():
    r = subprocess.run(["python3", str(ROOT / "tools" / "gen-protocol"), "--check"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_generated_c_compiles_for_the_avr_without_warnings(tmp_path):
    avr = shutil.which("avr-gcc")
    assert avr, "avr-gcc is required (tools/setup.sh installs gcc-avr)"
    subprocess.run([avr, "-mmcu=atmega2560", "-Os", "-std=gnu99", "-Wall", "-Wextra", "-Werror", "-c",
                    str(CORE / "gs_protocol.c"), "-o", str(tmp_path / "gs.o")], check=True)
