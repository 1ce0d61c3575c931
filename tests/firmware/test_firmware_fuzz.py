"""A bounded libFuzzer run (ASan + UBSan) of the frame receiver and dispatcher, seeded from the golden vectors."""

from gripsense.firmware_sim.fuzz import run_fuzzer, seed_corpus


def test_seed_corpus_holds_every_vector(tmp_path):
    assert seed_corpus(tmp_path) > 100
    assert (tmp_path / "all-vectors").stat().st_size > 1000


def test_fuzzing_finds_no_crash(tmp_path):
    result = run_fuzzer(seconds=20, seed=1, corpus_dir=tmp_path / "corpus")
    assert not result.crashed, result.log_tail
    assert result.runs > 2000, result.log_tail   # it really ran
