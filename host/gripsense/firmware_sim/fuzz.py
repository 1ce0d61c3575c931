"""Run the libFuzzer harness of the frame receiver and dispatcher for a bounded time, seeded from the vectors."""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from gripsense.firmware_sim.build import BUILD_DIR, FIRMWARE_DIR, build

VECTORS_DIR = FIRMWARE_DIR.parent / "protocol" / "vectors"


@dataclass
class FuzzResult:
    returncode: int
    runs: int
    corpus_dir: Path
    log_tail: str

    @property
    def crashed(self) -> bool:
        return self.returncode != 0


def seed_corpus(directory: Path) -> int:
    """One file per golden vector frame, plus one with every vector back to back; returns the count."""
    directory.mkdir(parents=True, exist_ok=True)
    frames = []
    for path in sorted(VECTORS_DIR.glob("*.json")):
        for v in json.loads(path.read_text()):
            frames.append(bytes.fromhex(v["frame_hex"]))
    for i, f in enumerate(frames):
        (directory / f"vector-{i:04d}").write_bytes(f)
    (directory / "all-vectors").write_bytes(b"".join(frames))
    # A grip: close, samples, lift, samples: the state-dependent paths need time to pass.
    (directory / "grip").write_bytes(b"".join(f for f in frames[:40]) + b"\xfe\x40" * 8)
    return len(frames) + 2


def run_fuzzer(seconds: int = 20, seed: int = 1, corpus_dir: Path | None = None) -> FuzzResult:
    """Fuzz for `seconds` with a fixed seed; a crash (sanitizer report) gives a non-zero return code."""
    binary = build("fuzz")
    corpus = corpus_dir or BUILD_DIR / "fuzz" / "corpus"
    seed_corpus(corpus)
    artifacts = BUILD_DIR / "fuzz" / "artifacts"
    artifacts.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run([str(binary), f"-max_total_time={seconds}", f"-seed={seed}", "-max_len=2048",
                           "-print_final_stats=1", f"-artifact_prefix={artifacts}/", str(corpus)],
                          capture_output=True, text=True, timeout=seconds + 120)
    runs = 0
    for line in proc.stderr.splitlines():
        if line.startswith("stat::number_of_executed_units:"):
            runs = int(line.split(":")[-1])
    return FuzzResult(proc.returncode, runs, corpus, proc.stderr[-3000:])
