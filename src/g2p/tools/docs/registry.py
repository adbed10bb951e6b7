"""Every block and inline value by name: the trees it is read from and the function that
renders it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from g2p.tools.docs.extensions import (
    MAX_TRAIN_S,
    audit_table,
    body_table,
    bridge_table,
    injury_ratio_range,
    injury_recovered,
    injury_table,
    lsq_within,
    maps_table,
    replication_authors,
    replication_cells,
    replication_range,
    replication_within,
)
from g2p.tools.docs.paper import (
    below_authors,
    best_below_worst,
    best_by_form,
    best_max,
    best_max_where,
    claim_value,
    claims,
    claims_by_form,
    errors_by_form,
    form_bound,
    form_by_configuration,
    headline,
    headline_holds,
    lsq_gap,
)
from g2p.tools.docs.trees import (
    AUDIT,
    AUTHORS,
    BEST,
    BRIDGE,
    DEFAULT,
    DESIGN_MAPS,
    DESIGN_MAPS_WIDE,
    INJURY,
    MYOELBOW,
    MYOFINGER,
    NONLINEAR,
    QUICK,
    TASKS,
    TINY,
    WIDE,
    WIDE_NONLINEAR,
    Entry,
    Tree,
    TreeSpec,
)

if TYPE_CHECKING:
    pass


# --- the registry --------------------------------------------------------------------------------

def _full(trees: Sequence[Tree]) -> str:
    return headline(trees, full=True)


def _short(trees: Sequence[Tree]) -> str:
    return headline(trees, full=False)


def _study(prefix: str, spec: TreeSpec) -> dict[str, Entry]:
    """The blocks and values every quadruped study has: headline, claims, their figures."""
    one = (spec,)
    return {
        f"{prefix}.headline": Entry(one, _short),
        f"{prefix}.headline_full": Entry(one, _full),
        f"{prefix}.claims": Entry(one, claims),
        f"{prefix}.best_max": Entry(one, best_max, value=True),
        f"{prefix}.best_max_median": Entry(one, lambda t: best_max(t, "median_deg"), value=True),
        f"{prefix}.best_max_where": Entry(one, best_max_where, value=True),
        f"{prefix}.headline_holds": Entry(one, headline_holds, value=True),
        f"{prefix}.best_below_worst": Entry(one, best_below_worst, value=True),
        f"{prefix}.below_authors": Entry(one, below_authors, value=True),
        f"{prefix}.lsq_gap": Entry(one, lsq_gap, value=True),
        **{f"{prefix}.claim_{'abcde'[n - 1]}_{task}": Entry(one, claim_value(n, task), value=True)
           for n in range(1, 6) for task in TASKS},
    }


def _forms(prefix: str, spec: TreeSpec) -> dict[str, Entry]:
    """The blocks and values of a study in two map forms."""
    one = (spec,)
    return {
        f"{prefix}.best_by_form": Entry(one, best_by_form),
        f"{prefix}.errors_by_form": Entry(one, errors_by_form),
        f"{prefix}.claims_by_form": Entry(one, claims_by_form),
        f"{prefix}.form_by_configuration": Entry(one, form_by_configuration),
        **{f"{prefix}.form_bound_{task}_{form}": Entry(one, form_bound(task, form), value=True)
           for task in TASKS for form in ("linear", "tanh")},
    }


#: Every block and value name the docs may use: its trees and its renderer.
REGISTRY: dict[str, Entry] = {
    **_study("default", DEFAULT),
    **_study("quick", QUICK),
    **_study("tiny", TINY),
    **_study("wide", WIDE),
    **_forms("nonlinear", NONLINEAR),
    **_forms("wide_nonlinear", WIDE_NONLINEAR),
    "default.audit": Entry((AUDIT,), audit_table),
    "authors.replication": Entry((AUTHORS,), replication_authors),
    "authors.cells": Entry((AUTHORS,), replication_cells),
    "authors.claims": Entry((AUTHORS, DEFAULT), claims),
    "authors.within": Entry((AUTHORS,), replication_within, value=True),
    "authors.best_cyclical": Entry((AUTHORS,), replication_range("cyclical"), value=True),
    "authors.best_p2p": Entry((AUTHORS,), replication_range("p2p"), value=True),
    "authors.bridge": Entry((BRIDGE,), bridge_table),
    "injury.best": Entry((INJURY,), injury_table(BEST)),
    "injury.best_tanh": Entry((INJURY,), injury_table(f"{BEST}-tanh")),
    "injury.recovered": Entry((INJURY,), injury_recovered((BEST, f"{BEST}-tanh")), value=True),
    "injury.ratio_range": Entry((INJURY,), injury_ratio_range((BEST, f"{BEST}-tanh")),
                                value=True),
    "bodies.myofinger": Entry((MYOFINGER,), body_table),
    "bodies.myoelbow": Entry((MYOELBOW,), body_table),
    "bodies.lsq_within": Entry((MYOFINGER, MYOELBOW), lsq_within, value=True),
    "design.maps": Entry((DESIGN_MAPS,), maps_table(MAX_TRAIN_S)),
    "design.maps_wide": Entry((DESIGN_MAPS_WIDE,), maps_table()),
}
