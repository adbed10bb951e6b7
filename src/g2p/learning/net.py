"""The G2P inverse map: kinematics (and touch) -> muscle activations.

The map is a multilayer perceptron with one hidden layer. Its activations
(``NetSpec.activation``) are the identity in the paper (``linear``), so the whole net is affine
and runs as its affine export (``to_affine``); ``tanh`` and ``logistic`` make it a nonlinear map,
which runs as the net itself (``g2p.learning.nonlinear``). Three architectures (``NetSpec.ann``)
share
one batched module of G groups: ``single`` (one net over all limbs, G=1), ``multi`` (one net
per limb: the quadruped's four legs, G=4) and ``hybrid`` (per-limb nets that also see the
touch of every limb). The limbs, their joints and muscles are the body's ``Layout``
(``NetSpec.layout``). Every group has the same input and output width, so the four per-leg
nets are trained together by batched matrix products instead of a Python loop over legs.
Training is ``g2p.learning.training``; the saved form, ``g2p.learning.checkpoint``.

Reproducibility: all randomness comes from ``torch.Generator`` objects seeded by explicit
arguments; nothing global is seeded or read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from g2p.config import check_activation, check_ann
from g2p.names import Layout


@dataclass(frozen=True)
class NetSpec:
    """Architecture of the inverse map; validated on construction so bad configs fail early."""

    ann: str
    tactile: bool
    hidden_single: int
    hidden_multi: int
    layout: Layout
    #: The hidden units' activation (``ann.activation``); a checkpoint without it is linear.
    activation: str = "linear"

    def __post_init__(self) -> None:
        check_ann(self.ann, self.tactile)
        check_activation(self.activation)
        if self.tactile and not self.layout.has_touch:
            raise ValueError("tactile input needs touch sensors; this body has none")
        for name in ("hidden_single", "hidden_multi"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")

    @property
    def linear(self) -> bool:
        """Identity activations: the net is an affine map (``to_affine``)."""
        return self.activation == "linear"


@dataclass
class AdamState:
    """Adam's moment estimates over the flat parameter vector, kept for warm starts."""

    step: int
    exp_avg: torch.Tensor
    exp_avg_sq: torch.Tensor

    @classmethod
    def zeros(cls, n: int) -> AdamState:
        return cls(0, torch.zeros(n, dtype=torch.float32), torch.zeros(n, dtype=torch.float32))

    def clone(self) -> AdamState:
        return AdamState(self.step, self.exp_avg.clone(), self.exp_avg_sq.clone())


def group_indices(spec: NetSpec) -> tuple[list[list[int]], list[list[int]], int]:
    """Per-group input indices (into ``input_cols``), output indices (into ``act_cols``),
    hidden size. The per-limb groups of ``multi`` and ``hybrid`` are batched together, so
    their limbs must have as many joints and as many muscles each (the quadruped's legs do)."""
    lay = spec.layout
    limbs = range(lay.n_limbs)
    touch_all = [lay.limb_touch_input(limb) for limb in limbs] if lay.has_touch else []
    if spec.ann == "single":
        inputs = list(range(lay.n_kinematic_inputs)) + (touch_all if spec.tactile else [])
        return [inputs], [list(range(lay.n_muscles))], spec.hidden_single
    if spec.ann == "multi":
        ins = [
            lay.limb_kinematic_inputs(limb)
            + ([lay.limb_touch_input(limb)] if spec.tactile else [])
            for limb in limbs
        ]
    else:  # hybrid (NetSpec guarantees tactile)
        ins = [lay.limb_kinematic_inputs(limb) + touch_all for limb in limbs]
    outs = [lay.limb_muscles(limb) for limb in limbs]
    if len({len(i) for i in ins}) > 1 or len({len(o) for o in outs}) > 1:
        raise ValueError(f"ann {spec.ann!r} needs limbs of equal size (joints and muscles); "
                         f"this body's limbs have {[len(o) for o in outs]} muscles")
    return ins, outs, spec.hidden_multi


def input_scale(X: np.ndarray) -> np.ndarray:
    """Per-column standard deviation of X, with zero or non-finite spreads replaced by 1.0.

    Dividing by it puts every input on a comparable scale; constant columns (e.g. touch when
    the foot never lands) are left unscaled instead of producing inf/NaN.
    """
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"X must be 2-D, got shape {X.shape}")
    with np.errstate(invalid="ignore", over="ignore"):
        s = np.std(X, axis=0) if X.shape[0] else np.ones(X.shape[1])
    return np.where(np.isfinite(s) & (s > 0), s, 1.0)


class InverseMap(torch.nn.Module):
    """Batched group of one-hidden-layer nets; see the module docstring.

    Weights: ``w1`` (G, n_in, H), ``b1`` (G, H), ``w2`` (G, H, n_out), ``b2`` (G, n_out).
    The nets see ``x / scale``. The four weight tensors are views of one flat vector
    (``flat``), so that one Adam update touches one vector.
    ``adam`` holds the Adam state so that training the same object again continues it
    (warm start); it is created by the first ``train`` call.
    """

    def __init__(self, spec: NetSpec, scale: np.ndarray, seed: int) -> None:
        super().__init__()
        scale = np.asarray(scale, dtype=np.float64)
        n_inputs = spec.layout.n_inputs
        if scale.shape != (n_inputs,) or not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"scale must be a positive finite vector of shape ({n_inputs},)")
        self.spec = spec
        ins, outs, hidden = group_indices(spec)
        n_groups, n_in, n_out = len(ins), len(ins[0]), len(outs[0])
        flat_out = [i for o in outs for i in o]
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float64))
        self.register_buffer("in_idx", torch.tensor(ins, dtype=torch.long))
        self.register_buffer("out_idx", torch.tensor(outs, dtype=torch.long))
        # Column of the flattened (group, output) vector that holds each ACT_COLS entry.
        self.register_buffer("out_perm", torch.tensor(np.argsort(flat_out), dtype=torch.long))
        gen = torch.Generator().manual_seed(int(seed))

        shapes = {
            "w1": ((n_groups, n_in, hidden), n_in),
            "b1": ((n_groups, hidden), n_in),
            "w2": ((n_groups, hidden, n_out), hidden),
            "b2": ((n_groups, n_out), hidden),
        }
        sizes = [math.prod(shape) for shape, _ in shapes.values()]
        # Explicit dtypes: torch's global default dtype must not change the weights.
        self.flat = torch.empty(sum(sizes), dtype=torch.float32)
        offset = 0
        for (name, (shape, fan_in)), size in zip(shapes.items(), sizes, strict=True):
            bound = 1.0 / math.sqrt(fan_in)  # PyTorch's nn.Linear default range
            view = self.flat[offset : offset + size].view(shape)
            view.copy_(torch.rand(shape, generator=gen, dtype=torch.float32) * (2 * bound) - bound)
            param = torch.nn.Parameter(view)  # shares storage with self.flat
            self.register_parameter(name, param)
            offset += size
        self.adam: AdamState | None = None

    @property
    def n_groups(self) -> int:
        return self.w1.shape[0]

    @property
    def layout(self) -> Layout:
        return self.spec.layout

    def scaled_rows(self, X: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Raw (N, inputs) inputs -> float32 (N, G * n_in): each group's inputs, divided by
        scale."""
        x = torch.as_tensor(check_2d(X, self.layout.n_inputs, "X"), dtype=torch.float32)
        cols = self.in_idx.reshape(-1)
        return x.index_select(1, cols).mul_((1.0 / self.scale[cols]).to(torch.float32))

    def grouped_targets(self, Y: np.ndarray | torch.Tensor) -> torch.Tensor:
        """(N, muscles) activations in ``act_cols`` order -> float32 (N, G * n_out) in group
        order."""
        y = torch.as_tensor(check_2d(Y, self.layout.n_muscles, "Y"), dtype=torch.float32)
        return y.index_select(1, self.out_idx.reshape(-1))

    def group_view(self, rows: torch.Tensor) -> torch.Tensor:
        """(N, G * k) row-major samples -> (G, N, k) view (no copy; bmm takes the strides)."""
        return rows.view(rows.shape[0], self.n_groups, -1).permute(1, 0, 2)

    def forward_grouped(self, xg: torch.Tensor) -> torch.Tensor:
        """(G, B, n_in) scaled inputs -> (G, B, n_out) activations."""
        if not self.spec.linear:
            return grouped_forward(xg, self.w1, self.b1, self.w2, self.b2, self.spec.activation)
        # bmm + add_ is several times faster on CPU than baddbmm with a broadcast bias.
        h = torch.bmm(xg, self.w1).add_(self.b1.unsqueeze(1))
        return torch.bmm(h, self.w2).add_(self.b2.unsqueeze(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw (N, inputs) float inputs -> (N, muscles) activations in ``act_cols`` order."""
        y = self.forward_grouped(self.group_view(self.scaled_rows(x)))
        return y.permute(1, 0, 2).reshape(y.shape[1], -1)[:, self.out_perm]


def hidden_activation(h: torch.Tensor, activation: str) -> torch.Tensor:
    """The hidden units' nonlinearity, applied to their summed inputs ``h``."""
    if activation == "tanh":
        return torch.tanh(h)
    if activation == "logistic":
        return torch.sigmoid(h)
    if activation == "linear":
        return h
    raise ValueError(f"unknown activation {activation!r}")


def grouped_forward(xg: torch.Tensor, w1: torch.Tensor, b1: torch.Tensor, w2: torch.Tensor,
                    b2: torch.Tensor, activation: str) -> torch.Tensor:
    """(G, B, n_in) scaled inputs -> (G, B, n_out): h = act(x W1 + b1), y = h W2 + b2, in the
    weights' dtype. The nonlinear nets' forward pass, in the module (float32) and in training
    (float64, ``g2p.learning.training``), with autograd's gradient through it."""
    h = hidden_activation(torch.bmm(xg, w1) + b1.unsqueeze(1), activation)
    return torch.bmm(h, w2) + b2.unsqueeze(1)


def check_2d(A: np.ndarray | torch.Tensor, n_cols: int, name: str) -> np.ndarray | torch.Tensor:
    if A.ndim != 2 or A.shape[1] != n_cols:
        raise ValueError(f"{name} must have shape (N, {n_cols}), got {tuple(A.shape)}")
    return A


def predict(model: InverseMap, X: np.ndarray) -> np.ndarray:
    """Activations (N, muscles) in ``act_cols`` order, float64, for raw inputs X (N, inputs).

    A linear net runs in float32, as it always has; a nonlinear one in float64 from its
    float32 weights (``predict64``), the arithmetic its trainer and its controller use."""
    if not model.spec.linear:
        return predict64(model, X)
    with torch.no_grad():
        return model(torch.as_tensor(np.asarray(X))).double().numpy()


def predict64(model: InverseMap, X: np.ndarray) -> np.ndarray:
    """The net's forward pass in float64 from its float32 weights (inputs scaled in float64:
    x * (1 / scale)): activations (N, muscles) in ``act_cols`` order."""
    x = torch.as_tensor(check_2d(np.asarray(X, dtype=np.float64), model.layout.n_inputs, "X"))
    cols = model.in_idx.reshape(-1)
    xs = x.index_select(1, cols) * (1.0 / model.scale)[cols]
    with torch.no_grad():
        y = grouped_forward(model.group_view(xs), *(w.detach().double() for w in (
            model.w1, model.b1, model.w2, model.b2)), model.spec.activation)
    return y.permute(1, 0, 2).reshape(y.shape[1], -1)[:, model.out_perm].numpy()


def to_affine(model: InverseMap) -> tuple[np.ndarray, np.ndarray]:
    """The whole map as act = W @ x + b over the RAW input vector: W (muscles, inputs),
    b (muscles,), float64 (the quadruped's (12, 28) and (12,)).

    Possible because every activation is the identity; a nonlinear net has no affine export
    (``ValueError``). The input scaling and the group structure are folded in; W is zero where
    a net does not see an input.
    """
    if not model.spec.linear:
        raise ValueError(f"a net with {model.spec.activation!r} activations is not affine; "
                         "it runs as itself (g2p.learning.nonlinear)")
    w1 = model.w1.detach().double().numpy()
    b1 = model.b1.detach().double().numpy()
    w2 = model.w2.detach().double().numpy()
    b2 = model.b2.detach().double().numpy()
    scale = model.scale.numpy()
    ins, outs = model.in_idx.numpy(), model.out_idx.numpy()
    W = np.zeros((model.layout.n_muscles, model.layout.n_inputs))
    b = np.zeros(model.layout.n_muscles)
    for g in range(ins.shape[0]):  # a few tiny groups, once per trial
        A = w1[g] @ w2[g]  # (n_in, n_out)
        W[np.ix_(outs[g], ins[g])] += A.T / scale[ins[g]]
        b[outs[g]] += b1[g] @ w2[g] + b2[g]
    return W, b

