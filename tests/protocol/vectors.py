"""Loads the golden protocol vectors for the protocol tests."""

import json
from pathlib import Path

VECTOR_DIR = Path(__file__).resolve().parents[2] / "protocol" / "vectors"


def load_vectors() -> list[dict]:
    out = []
    for path in sorted(VECTOR_DIR.glob("*.json")):
        out.extend(json.loads(path.read_text()))
    return out
