"""The G2P inverse map: kinematics (and touch) -> muscle activations.

The map is a multilayer perceptron with one hidden layer and identity activations, so the
whole net is affine. Three architectures (``NetSpec.ann``) share one batched module of G
groups: ``single`` (one net over all legs, G=1), ``multi`` (one net per leg, G=4) and
``hybrid`` (per-leg nets that also see the touch of all four feet, G=4). Every group has the
same input and output width, so the four per-leg nets are trained together by batched matrix
products instead of a Python loop over legs.

Reproducibility: all randomness comes from ``torch.Generator`` objects seeded by explicit
arguments; nothing global is seeded or read. Bitwise-identical results for the same seed and
data additionally require torch to run on one thread (``torch.set_num_threads(1)``, set by
the caller), because multi-threaded CPU kernels may sum in a different order.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from g2p.config import ANNS
from g2p.layout import (
    INPUT_COLS,
    N_KINEMATIC_INPUTS,
    N_LEGS,
    N_MUSCLES,
    leg_kinematic_inputs,
    leg_muscles,
    leg_touch_input,
)

N_INPUTS = len(INPUT_COLS)  # 28

#: Adam's moment decay rates and epsilon, fixed to the standard values of Kingma & Ba (2015)
#: (also torch.optim.Adam's); only the learning rate is a study parameter.
ADAM_BETAS: tuple[float, float] = (0.9, 0.999)
ADAM_EPS = 1e-8

CHECKPOINT_FORMAT = "g2p-inverse-map"
CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class NetSpec:
    """Architecture of the inverse map; validated on construction so bad configs fail early."""

    ann: str
    tactile: bool
    hidden_single: int
    hidden_multi: int

    def __post_init__(self) -> None:
        if self.ann not in ANNS:
            raise ValueError(f"unknown ann {self.ann!r}; allowed: {', '.join(ANNS)}")
        if self.ann == "hybrid" and not self.tactile:
            raise ValueError("ann 'hybrid' needs tactile input (tactile=True)")
        for name in ("hidden_single", "hidden_multi"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")


@dataclass(frozen=True)
class TrainParams:
    """Optimiser and early-stopping settings (all supplied by the configuration)."""

    lr: float
    val_fraction: float
    patience: int
    batch_size: int

    def __post_init__(self) -> None:
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"lr must be positive and finite, got {self.lr!r}")
        if not 0 < self.val_fraction < 1:
            raise ValueError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")
        if self.patience < 1:
            raise ValueError(f"patience must be >= 1, got {self.patience!r}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size!r}")


@dataclass
class TrainResult:
    """Learning curve of one ``train`` call (losses are MSE over all muscle activations).

    ``initial_val_loss`` is the validation loss of the weights the call started from;
    ``best_epoch`` is the 1-based epoch whose weights were kept (0: none beat the start).
    """

    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    epochs_run: int = 0
    best_epoch: int = 0
    initial_val_loss: float = float("nan")
    best_val_loss: float = float("nan")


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
    """Per-group input indices (into INPUT_COLS), output indices (into ACT_COLS), hidden size."""
    touch_all = [leg_touch_input(leg) for leg in range(N_LEGS)]
    if spec.ann == "single":
        inputs = list(range(N_KINEMATIC_INPUTS)) + (touch_all if spec.tactile else [])
        return [inputs], [list(range(N_MUSCLES))], spec.hidden_single
    if spec.ann == "multi":
        ins = [
            leg_kinematic_inputs(leg) + ([leg_touch_input(leg)] if spec.tactile else [])
            for leg in range(N_LEGS)
        ]
    else:  # hybrid (NetSpec guarantees tactile)
        ins = [leg_kinematic_inputs(leg) + touch_all for leg in range(N_LEGS)]
    return ins, [leg_muscles(leg) for leg in range(N_LEGS)], spec.hidden_multi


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
    """Batched group of linear one-hidden-layer nets; see the module docstring.

    Weights: ``w1`` (G, n_in, H), ``b1`` (G, H), ``w2`` (G, H, n_out), ``b2`` (G, n_out).
    The nets see ``x / scale``. The four weight tensors are views of one flat vector
    (``flat``, gradients in ``flat_grad``) so that one Adam update touches one tensor.
    ``adam`` holds the Adam state so that training the same object again continues it
    (warm start); it is created by the first ``train`` call.
    """

    def __init__(self, spec: NetSpec, scale: np.ndarray, seed: int) -> None:
        super().__init__()
        scale = np.asarray(scale, dtype=np.float64)
        if scale.shape != (N_INPUTS,) or not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"scale must be a positive finite vector of shape ({N_INPUTS},)")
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
        self.flat_grad = torch.zeros(sum(sizes), dtype=torch.float32)
        offset = 0
        for (name, (shape, fan_in)), size in zip(shapes.items(), sizes, strict=True):
            bound = 1.0 / math.sqrt(fan_in)  # PyTorch's nn.Linear default range
            view = self.flat[offset : offset + size].view(shape)
            view.copy_(torch.rand(shape, generator=gen, dtype=torch.float32) * (2 * bound) - bound)
            param = torch.nn.Parameter(view)  # shares storage with self.flat
            param.grad = self.flat_grad[offset : offset + size].view(shape)
            self.register_parameter(name, param)
            offset += size
        self.adam: AdamState | None = None

    @property
    def n_groups(self) -> int:
        return self.w1.shape[0]

    def scaled_rows(self, X: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Raw (N, 28) inputs -> float32 (N, G * n_in): each group's inputs, divided by scale."""
        x = torch.as_tensor(_check_2d(X, N_INPUTS, "X"), dtype=torch.float32)
        cols = self.in_idx.reshape(-1)
        return x.index_select(1, cols).mul_((1.0 / self.scale[cols]).to(torch.float32))

    def grouped_targets(self, Y: np.ndarray | torch.Tensor) -> torch.Tensor:
        """(N, 12) activations in ACT_COLS order -> float32 (N, G * n_out) in group order."""
        y = torch.as_tensor(_check_2d(Y, N_MUSCLES, "Y"), dtype=torch.float32)
        return y.index_select(1, self.out_idx.reshape(-1))

    def group_view(self, rows: torch.Tensor) -> torch.Tensor:
        """(N, G * k) row-major samples -> (G, N, k) view (no copy; bmm takes the strides)."""
        return rows.view(rows.shape[0], self.n_groups, -1).permute(1, 0, 2)

    def forward_grouped(self, xg: torch.Tensor) -> torch.Tensor:
        """(G, B, n_in) scaled inputs -> (G, B, n_out) activations (identity activations)."""
        # bmm + add_ is several times faster on CPU than baddbmm with a broadcast bias.
        h = torch.bmm(xg, self.w1).add_(self.b1.unsqueeze(1))
        return torch.bmm(h, self.w2).add_(self.b2.unsqueeze(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw (N, 28) float inputs -> (N, 12) activations in ACT_COLS order."""
        y = self.forward_grouped(self.group_view(self.scaled_rows(x)))
        return y.permute(1, 0, 2).reshape(y.shape[1], -1)[:, self.out_perm]


def _check_2d(A: np.ndarray | torch.Tensor, n_cols: int, name: str) -> np.ndarray | torch.Tensor:
    if A.ndim != 2 or A.shape[1] != n_cols:
        raise ValueError(f"{name} must have shape (N, {n_cols}), got {tuple(A.shape)}")
    return A


def _adam_step(flat: torch.Tensor, grad: torch.Tensor, st: AdamState, lr: float,
               buf: torch.Tensor) -> None:
    """One Adam update of ``flat`` in place (same formula as torch.optim.Adam, no decay).

    Hand-written on the single flat vector: seven tensor ops instead of torch.optim's
    per-call Python overhead, which was the largest cost of a minibatch step.
    """
    beta1, beta2 = ADAM_BETAS
    st.step += 1
    st.exp_avg.lerp_(grad, 1 - beta1)
    st.exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    bias1 = 1 - beta1**st.step
    bias2 = 1 - beta2**st.step
    torch.sqrt(st.exp_avg_sq, out=buf)
    buf.div_(math.sqrt(bias2)).add_(ADAM_EPS)
    flat.addcdiv_(st.exp_avg, buf, value=-lr / bias1)


def _sse_and_grads(model: InverseMap, xb: torch.Tensor, yb: torch.Tensor) -> torch.Tensor:
    """Sum of squared errors of a minibatch; writes the exact gradient of its MSE into
    ``flat_grad`` (the gradients' storage). xb: (G, B, n_in), yb: (G, B, n_out).

    Because both layers are linear (h = x W1 + b1), backpropagation needs the batch only
    through C = xb^T r and s = sum(r) (r = residual): dW1 = C W2^T, db1 = s W2^T,
    dW2 = h^T r = W1^T C + b1^T s, db2 = s, and the prediction is xb (W1 W2) + (b1 W2 + b2).
    This is the same gradient as autograd's through the two layers, at a third of the
    arithmetic and without autograd's per-op overhead; both dominated the step time for such
    tiny layers.
    """
    w1, b1, w2, b2 = model.w1, model.b1, model.w2, model.b2
    with torch.no_grad():
        w_eff = torch.bmm(w1, w2)  # (G, n_in, n_out)
        b_eff = torch.baddbmm(b2.unsqueeze(1), b1.unsqueeze(1), w2)  # (G, 1, n_out)
        r = torch.bmm(xb, w_eff).add_(b_eff).sub_(yb)  # residual (G, B, n_out)
        sse = torch.vdot(r.view(-1), r.view(-1))
        r.mul_(2.0 / r.numel())  # d(mean squared error) / d(prediction)
        c = torch.bmm(xb.transpose(1, 2), r)  # (G, n_in, n_out)
        s = b2.grad.unsqueeze(1)  # (G, 1, n_out) view of db2's storage
        torch.sum(r, 1, keepdim=True, out=s)
        w2_t = w2.transpose(1, 2)
        torch.bmm(c, w2_t, out=w1.grad)
        torch.bmm(s, w2_t, out=b1.grad.unsqueeze(1))
        torch.bmm(w1.transpose(1, 2), c, out=w2.grad).baddbmm_(b1.unsqueeze(2), s)
    return sse


def _mse(model: InverseMap, xg: torch.Tensor, yg: torch.Tensor) -> float:
    with torch.no_grad():
        return float(torch.mean((model.forward_grouped(xg) - yg) ** 2))


def train(
    model: InverseMap,
    X: np.ndarray,
    Y: np.ndarray,
    epochs: int,
    params: TrainParams,
    seed: int,
) -> TrainResult:
    """Fit ``model`` in place to Y (N, 12) from X (N, 28), continuing from its current state.

    Adam (state kept on ``model.adam``) on the MSE over all activations; a seeded random
    ``val_fraction`` split; seeded shuffled minibatches; early stopping after ``patience``
    epochs without a strictly lower validation loss. At the end the weights and the Adam
    state of the best-validation epoch are restored; the starting weights count as a
    candidate, so a warm-started call never leaves the map worse on its validation split.
    Tensors are built once; each minibatch is one row gather through a permutation.
    """
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 0:
        raise ValueError(f"epochs must be a non-negative int, got {epochs!r}")
    X, Y = np.asarray(X), np.asarray(Y)
    if X.shape[0] != Y.shape[0]:
        raise ValueError(f"X and Y differ in length: {X.shape[0]} vs {Y.shape[0]}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError("X and Y must be finite")
    n = X.shape[0]
    n_val = int(round(params.val_fraction * n))
    n_train = n - n_val
    if n_val < 1 or n_train < 1:
        raise ValueError(f"{n} samples are too few for val_fraction {params.val_fraction}")
    # One row per sample: the groups' scaled inputs, then the targets in group order.
    rows = torch.cat([model.scaled_rows(X), model.grouped_targets(Y)], dim=1)
    k = rows.shape[1] - N_MUSCLES

    def split(r: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return model.group_view(r[:, :k]), model.group_view(r[:, k:])

    gen = torch.Generator().manual_seed(int(seed))
    perm = torch.randperm(n, generator=gen)
    xv, yv = split(rows.index_select(0, perm[:n_val]))
    train_rows = rows.index_select(0, perm[n_val:])
    del rows

    if model.adam is None:
        model.adam = AdamState.zeros(model.flat.numel())
    flat, grad, lr = model.flat, model.flat_grad, params.lr
    buf = torch.empty_like(flat)

    result = TrainResult()
    best = result.initial_val_loss = _mse(model, xv, yv)
    best_flat, best_adam = flat.clone(), model.adam.clone()
    bs = params.batch_size
    stale = 0
    # Each epoch gathers the shuffled training rows into one fixed buffer (a sequential
    # gather is far cheaper than many small random ones), so the minibatch views are made once.
    epoch_rows = torch.empty_like(train_rows)
    batches = [split(epoch_rows[s : s + bs]) for s in range(0, n_train, bs)]
    for epoch in range(1, epochs + 1):
        order = torch.randperm(n_train, generator=gen)
        torch.index_select(train_rows, 0, order, out=epoch_rows)
        total = torch.zeros((), dtype=torch.float64)
        for xb, yb in batches:
            total += _sse_and_grads(model, xb, yb)
            _adam_step(flat, grad, model.adam, lr, buf)
        val = _mse(model, xv, yv)
        result.train_loss.append(float(total) / (n_train * N_MUSCLES))
        result.val_loss.append(val)
        result.epochs_run = epoch
        if val < best:
            best, stale, result.best_epoch = val, 0, epoch
            best_flat, best_adam = flat.clone(), model.adam.clone()
        else:
            stale += 1
            if stale >= params.patience:
                break
    flat.copy_(best_flat)
    model.adam = best_adam
    result.best_val_loss = best
    return result


def predict(model: InverseMap, X: np.ndarray) -> np.ndarray:
    """Activations (N, 12) in ACT_COLS order, float64, for raw inputs X (N, 28)."""
    with torch.no_grad():
        return model(torch.as_tensor(np.asarray(X))).double().numpy()


def to_affine(model: InverseMap) -> tuple[np.ndarray, np.ndarray]:
    """The whole map as act = W @ x + b over the RAW 28-vector: W (12, 28), b (12,), float64.

    Possible because every activation is the identity. The input scaling and the group
    structure are folded in; W is zero where a net does not see an input.
    """
    w1 = model.w1.detach().double().numpy()
    b1 = model.b1.detach().double().numpy()
    w2 = model.w2.detach().double().numpy()
    b2 = model.b2.detach().double().numpy()
    scale = model.scale.numpy()
    ins, outs = model.in_idx.numpy(), model.out_idx.numpy()
    W = np.zeros((N_MUSCLES, N_INPUTS))
    b = np.zeros(N_MUSCLES)
    for g in range(ins.shape[0]):  # at most 4 tiny groups, once per trial
        A = w1[g] @ w2[g]  # (n_in, n_out)
        W[np.ix_(outs[g], ins[g])] += A.T / scale[ins[g]]
        b[outs[g]] += b1[g] @ w2[g] + b2[g]
    return W, b


def save_checkpoint(model: InverseMap, path: str | os.PathLike, metadata: dict) -> None:
    """Write weights, scale, NetSpec, Adam state and metadata atomically (temp + os.replace).

    ``metadata`` must be JSON-serialisable; it is stored as a JSON string so that what is
    loaded back compares exactly like JSON values (tuples become lists, and so on).
    """
    path = Path(path)
    try:
        meta_json = json.dumps(metadata, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"checkpoint metadata is not JSON-serialisable: {exc}") from exc
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "spec": asdict(model.spec),
        "scale": model.scale.clone(),
        "weights": {k: v.detach().clone() for k, v in model.state_dict().items()},
        "adam": None if model.adam is None else asdict(model.adam),
        "metadata": meta_json,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(payload, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load_checkpoint(
    path: str | os.PathLike, expect: dict | None = None
) -> tuple[InverseMap, dict]:
    """Load a checkpoint written by ``save_checkpoint``; returns (model, metadata).

    Raises ValueError naming the file if it is not a valid checkpoint, or if any key of
    ``expect`` is missing from the metadata or differs from it (e.g. another configuration).
    """
    path = Path(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many types for truncated or foreign files
        raise ValueError(f"{path}: not a readable inverse-map checkpoint ({exc})") from exc
    try:
        if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("missing inverse-map format marker")
        if payload.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"unsupported version {payload.get('version')!r}")
        metadata = json.loads(payload["metadata"])
        if not isinstance(metadata, dict):
            raise ValueError("metadata is not a JSON object")
        spec = NetSpec(**payload["spec"])
        model = InverseMap(spec, payload["scale"].numpy(), seed=0)
        model.load_state_dict(payload["weights"], strict=True)
        adam = payload["adam"]
        if adam is not None:
            n = model.flat.numel()
            moments = (adam["exp_avg"], adam["exp_avg_sq"])
            if any(m.shape != (n,) or m.dtype != torch.float32 for m in moments):
                raise ValueError("Adam state does not match the weights")
            model.adam = AdamState(int(adam["step"]), *(m.contiguous() for m in moments))
    except Exception as exc:
        raise ValueError(f"{path}: invalid inverse-map checkpoint ({exc})") from exc
    for key, want in (expect or {}).items():
        want = json.loads(json.dumps(want))  # compare as JSON values, like the stored ones
        if key not in metadata:
            raise ValueError(f"{path}: metadata has no key {key!r} (expected {want!r})")
        if metadata[key] != want:
            raise ValueError(
                f"{path}: metadata {key!r} is {metadata[key]!r}, expected {want!r}"
            )
    return model, metadata
