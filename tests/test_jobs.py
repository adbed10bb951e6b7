"""How runs are packed into jobs: chunks of seeds and their rule names."""

from __future__ import annotations

import pytest

from g2p.jobs import chunk_rule, seed_chunks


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


def test_loading_pauses_the_collector_then_freezes_what_it_built():
    import gc

    from g2p.jobs import loading

    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    try:
        with loading():
            assert not gc.isenabled(), "the collector ran during a job's heavy imports"
            built = [[i] for i in range(1000)]  # stands for what an import builds
        assert gc.isenabled(), "the collector stayed off after the imports"
        assert gc.get_freeze_count() >= frozen + len(built)
        gc.disable()  # a caller that had it off keeps it off
        with loading():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
        gc.unfreeze()
