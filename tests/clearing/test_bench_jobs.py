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


def test_resume_after_a_kill_between_a_scenes_attempts_and_its_row_counts_them_once(tmp_path):
    # the kill: scene 1's attempts were appended, its scenes.csv row never was
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    run_bench(out=whole, say=lambda s: None, **TINY)
    run_bench(out=killed, say=lambda s: None, **dict(TINY, scenes=1))
    with open(whole / "attempts.csv", newline="") as fh:
        orphans = [r for r in csv.DictReader(fh) if r["scene"] == "1"]
    assert orphans
    with open(killed / "attempts.csv", "a", newline="") as fh:
        csv.DictWriter(fh, list(orphans[0])).writerows(orphans)
    run_bench(out=killed, resume=True, say=lambda s: None, **TINY)
    for name in ("scenes.csv", "attempts.csv"):
        assert _rows(killed / name) == _rows(whole / name), name
