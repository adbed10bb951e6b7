"""How runs are packed into jobs: chunks of seeds, a seed run alone, and their rule names."""

from __future__ import annotations

import pytest

from g2p.pipeline.jobs import chunk_rule, seed_chunks
from g2p.pipeline.planning import ALONE_ENV, alone_seeds, seed_job_rule, seed_jobs


def test_seed_chunks_by_value_so_a_new_seed_reruns_only_its_chunk():
    assert seed_chunks(list(range(14)), 7) == [list(range(7)), list(range(7, 14))]
    # by value, not position: seed 14 opens a chunk of its own, the others stay as they were
    assert seed_chunks(list(range(15)), 7)[:2] == seed_chunks(list(range(14)), 7)
    assert seed_chunks([13, 0, 7, 3], 7) == [[0, 3], [13, 7]]  # config order within a chunk
    assert seed_chunks([5, 1], 1) == [[1], [5]]
    with pytest.raises(ValueError, match="seeds_per_job"):
        seed_chunks([0], 0)


def test_chunk_rule_names_the_range_it_covers():
    assert chunk_rule("learn", 3, 1) == "learn_seed3"
    assert chunk_rule("learn", 3, 7) == "learn_seeds0to6"
    assert chunk_rule("stage_backward", 13, 7) == "stage_backward_seeds7to13"
    for seeds in seed_chunks(list(range(20)), 7):
        assert len({chunk_rule("backward", s, 7) for s in seeds}) == 1


def test_loading_pauses_the_collector_then_freezes_what_its_imports_built(tmp_path,
                                                                         monkeypatch):
    import gc
    import importlib
    import sys

    from g2p.pipeline.jobs import loading

    (tmp_path / "g2p_test_heavy_module.py").write_text(
        "import weakref\n"
        "class Cycle:\n    pass\n"
        "_garbage = Cycle()\n_garbage.me = _garbage\n"  # import-time garbage, in a cycle
        "GARBAGE = weakref.ref(_garbage)\ndel _garbage\n"
        "TABLE = [[i] for i in range(1000)]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    try:
        with loading():
            assert not gc.isenabled(), "the collector ran during a job's heavy imports"
            heavy = importlib.import_module("g2p_test_heavy_module")
        assert gc.isenabled(), "the collector stayed off after the imports"
        assert gc.get_freeze_count() >= frozen + len(heavy.TABLE), "the import was not frozen"
        assert heavy.GARBAGE() is None, "the import's garbage was frozen, not collected"
        # the next run in the process imports nothing: its garbage must stay collectable
        frozen = gc.get_freeze_count()
        with loading():
            import g2p_test_heavy_module  # noqa: F401  (already imported)
            garbage = [[i] for i in range(1000)]
        assert gc.get_freeze_count() == frozen, "froze objects no import built"
        del garbage
        gc.disable()  # a caller that had it off keeps it off
        with loading():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
        gc.unfreeze()
        sys.modules.pop("g2p_test_heavy_module", None)


def test_a_seed_named_by_its_file_runs_alone_with_its_chunk_for_params(monkeypatch):
    """Targets that are one seed's files put that seed in a job of its own; the chunk's other
    seeds share one; job processes read the head's choice from the environment."""
    monkeypatch.delenv(ALONE_ENV, raising=False)
    argv = ["--cores", "2", "results/runs/E2H/cyclical/fb1-tac1-multi/seed3/backward.parquet",
            "results/babble/air/seed9.parquet", "--configfile", "config/config.yaml",
            "results/tables/forward.parquet", "other/runs/x/seed5/forward.parquet"]
    assert alone_seeds(argv, "results") == {3, 9}
    assert alone_seeds(["all"], "results/tiny", main_process=False) == {3, 9}
    assert alone_seeds(["results/tiny/runs/t/c/f/seed1/model.pt"], "results/tiny") == {1}
    assert seed_jobs(list(range(14)), 7, {3}) == [
        (list(range(7)), [3]), (list(range(7)), [0, 1, 2, 4, 5, 6]), (list(range(7, 14)),) * 2]
    assert seed_jobs([0, 1, 2], 7) == [([0, 1, 2], [0, 1, 2])]
    assert seed_jobs([3], 7, {3}) == [([3], [3])]
    assert seed_job_rule("learn", list(range(7)), [3], 7) == "learn_seed3"
    assert seed_job_rule("learn", list(range(7)), [0, 1, 2, 4, 5, 6], 7) == "learn_seeds0to6"
    assert seed_job_rule("learn", list(range(7)), list(range(7)), 7) == "learn_seeds0to6"
