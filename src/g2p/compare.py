"""Compare two results roots by their data, not their metadata (provenance, commit, encoding).

``python -m g2p.compare REF NEW`` checks that a change to the code left a preset's results
bitwise the same: every Parquet file of REF is in NEW with the same values in each column both
have (floats compared by their bits, so NaN equals NaN and -0.0 differs from 0.0), and every
``.npz`` array (the exported maps) is equal byte for byte. Per-step attempt records are
compared on the attempts NEW kept (``learn.keep_every_attempt`` keeps fewer than before):
rows are matched by ``stage, case, refinement``. Columns only one side has (NEW's ``qpos_*``,
REF's ``dq_*`` and ``ddq_*`` in attempt records) are listed, not compared. Exits 1 on any
difference.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import polars as pl

from g2p import io

#: Columns that identify one attempt inside a per-step record.
ATTEMPT_KEYS = ("stage", "case", "refinement")


def _as_bits(s: pl.Series) -> np.ndarray | list:
    """A column as comparable values: float bit patterns, nulls kept as None."""
    if s.dtype in (pl.Float32, pl.Float64):
        arr = s.to_numpy(allow_copy=True)
        if s.null_count():
            mask = s.is_null().to_numpy()
            arr = np.where(mask, 0, arr).astype(arr.dtype)
            view = arr.view(np.uint32 if s.dtype == pl.Float32 else np.uint64).astype(object)
            view[mask] = None
            return list(view)
        return arr.view(np.uint32 if s.dtype == pl.Float32 else np.uint64)
    return s.to_list()


def compare_frames(ref: pl.DataFrame, new: pl.DataFrame) -> list[str]:
    """Differences between two tables' data on their shared columns (empty: equal).

    A per-step attempt record with fewer rows in NEW is compared on the attempts NEW kept.
    """
    keys = list(ATTEMPT_KEYS)
    if len(ref) != len(new) and all(k in ref.columns and k in new.columns for k in keys):
        kept = new.select(keys).unique(maintain_order=True)
        ref = ref.join(kept, on=keys, how="semi", maintain_order="left")
    if len(ref) != len(new):
        return [f"rows: {len(ref)} vs {len(new)}"]
    out = []
    for c in (c for c in ref.columns if c in new.columns):
        if ref[c].dtype != new[c].dtype:
            out.append(f"column {c}: dtype {ref[c].dtype} vs {new[c].dtype}")
            continue
        a, b = _as_bits(ref[c]), _as_bits(new[c])
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
            equal = np.array_equal(a, b)
        else:
            equal = list(a) == list(b)
        if not equal:
            out.append(f"column {c}: values differ")
    return out


def compare_roots(ref: Path, new: Path) -> tuple[list[str], list[str]]:
    """(differences, notes) over every ``.parquet`` and ``.npz`` file of ``ref``."""
    diffs, notes = [], []
    files = sorted(p for p in ref.rglob("*") if p.suffix in (".parquet", ".npz"))
    for p in files:
        rel = p.relative_to(ref)
        q = new / rel
        if not q.is_file():
            diffs.append(f"{rel}: missing in NEW")
            continue
        if p.suffix == ".npz":
            a, b = io.load_npz(p), io.load_npz(q)
            for k in sorted(set(a) | set(b)):
                if k == "meta":
                    continue
                if k not in a or k not in b or a[k].tobytes() != b[k].tobytes() or (
                        a[k].dtype != b[k].dtype or a[k].shape != b[k].shape):
                    diffs.append(f"{rel}: array {k} differs")
            continue
        r, n = io.read_parquet(p), io.read_parquet(q)
        diffs += [f"{rel}: {d}" for d in compare_frames(r, n)]
        only_ref = [c for c in r.columns if c not in n.columns]
        only_new = [c for c in n.columns if c not in r.columns]
        if only_ref or only_new or len(r) != len(n):
            notes.append(f"{rel}: rows {len(r)} -> {len(n)}; only REF {_short(only_ref)}; "
                         f"only NEW {_short(only_new)}")
    extra = sorted(str(p.relative_to(new)) for p in new.rglob("*")
                   if p.suffix in (".parquet", ".npz") and not (ref / p.relative_to(new)).exists())
    notes += [f"{e}: only in NEW" for e in extra]
    return diffs, notes


def _short(cols: list[str]) -> str:
    return "[]" if not cols else f"[{cols[0]} .. {cols[-1]}] ({len(cols)})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m g2p.compare", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ref", type=Path, help="results root before the change")
    ap.add_argument("new", type=Path, help="results root after the change")
    ap.add_argument("-v", "--verbose", action="store_true", help="list column/row notes")
    args = ap.parse_args(argv)
    diffs, notes = compare_roots(args.ref, args.new)
    n = sum(1 for p in args.ref.rglob("*") if p.suffix in (".parquet", ".npz"))
    if args.verbose:
        print("\n".join(notes))
    print("\n".join(diffs) if diffs else f"equal data: {n} files of {args.ref} in {args.new}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
