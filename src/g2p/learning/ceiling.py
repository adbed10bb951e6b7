"""The learnable-ceiling reference: a wide nonlinear net trained to convergence on a run's rows.

The least-squares reference is the best affine map of a run's final rows; this one estimates
what a map of free form learns from the same rows: one hidden layer of ``hidden_units``
(split evenly over a per-leg structure's nets), trained from fresh weights until its
validation loss stops falling (``ann.patience``), at most ``max_epochs``, then run through the
same backward test. Between the two a cell says which limit binds (``g2p.analysis.limits``).
"""

from __future__ import annotations

import numpy as np
import torch

from g2p.config import Configuration, rng
from g2p.learning.net import InverseMap, NetSpec
from g2p.learning.training import TrainParams, TrainResult, train_rows
from g2p.settings import Ann, Ceiling


def ceiling_spec(spec: NetSpec, ceiling: Ceiling) -> NetSpec:
    """The reference's net: the run's structure and inputs, ``ceiling.hidden_units`` hidden
    units in all (a per-leg structure's nets share them evenly)."""
    groups = 1 if spec.ann == "single" else spec.layout.n_limbs
    if ceiling.hidden_units % groups:
        raise ValueError(f"ceiling.hidden_units {ceiling.hidden_units} does not split evenly "
                         f"over the {groups} nets of ann {spec.ann!r}")
    per_net = ceiling.hidden_units // groups
    return NetSpec(ann=spec.ann, tactile=spec.tactile, hidden_single=per_net,
                   hidden_multi=per_net, layout=spec.layout, activation=ceiling.activation)


def learnable_ceiling(rows: torch.Tensor, spec: NetSpec, scale: np.ndarray, ceiling: Ceiling,
                      ann: Ann, seed: int, curriculum: str, task: str, conf: Configuration,
                      weights: np.ndarray | None = None) -> tuple[InverseMap, TrainResult]:
    """The ceiling net of one run, trained on ``rows`` (the run's final data, as
    ``sample_rows``) with the run's input ``scale``: fresh weights and its own split, both from
    the stream (seed, 'ceiling', curriculum, task, configuration); Adam at ``ann.lr``,
    ``ann.val_fraction``, early stopping after ``ann.patience`` epochs without a lower
    validation loss, the best-validation weights kept. ``weights``: the rows' weights of the
    run's data policy (``Dataset.weights``; None: 1 each), as the run's own training had."""
    stream = rng(seed, "ceiling", curriculum, task, conf.name)
    init_seed, split_seed = (int(v) for v in stream.integers(2**31, size=2))
    model = InverseMap(ceiling_spec(spec, ceiling), scale, init_seed)
    params = TrainParams(lr=ann.lr, val_fraction=ann.val_fraction, patience=ann.patience,
                         batch_size=ceiling.batch_size)
    return model, train_rows(model, rows, ceiling.max_epochs, params, split_seed,
                             weights=weights)
