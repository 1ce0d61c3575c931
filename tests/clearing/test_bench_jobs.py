"""`bench clear --jobs N`: scenes in N worker processes, the parent alone writes the tables; the rows do not depend on N."""

import csv

import pytest

from gripsense.clearing.bench import run_bench

TINY = dict(scenes=2, objects=(3, 3), seed=4, conditions=["cup_only"], max_attempts=1)


def _rows(path):
    with open(path, newline="") as fh:
        return sorted(tuple(r.items()) for r in csv.DictReader(fh))


def test_two_workers_give_the_rows_one_gives_and_ctrl_c_keeps_what_finished(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    run_bench(out=one, jobs=1, say=lambda s: None, **TINY)

    def stop_after_first(line):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):                 # Ctrl-C as the first scene ends: the other worker stops
        run_bench(out=two, jobs=2, say=stop_after_first, **TINY)
    assert len(_rows(two / "scenes.csv")) == 1
    run_bench(out=two, jobs=2, resume=True, say=lambda s: None, **TINY)
    for name in ("scenes.csv", "attempts.csv"):
        assert _rows(two / name) == _rows(one / name), name
    assert len(_rows(one / "scenes.csv")) == 2


def test_jobs_below_one_is_refused_in_one_line(tmp_path):
    from gripsense.errors import InputError
    with pytest.raises(InputError, match="--jobs 0"):
        run_bench(out=tmp_path, jobs=0, **TINY)
