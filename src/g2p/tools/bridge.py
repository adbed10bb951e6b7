"""The bridge from the authors' robot to ours: which of the preset's differences moves the error.

``config/authors.yaml`` differs from the default study in a list of config keys (their body,
their protocol). The bridge starts from the authors' preset and switches one key at a time
back to the default's value, runs the same small grid on each (by default the best
configuration, cyclical, E2H, seeds 0-4), and sets each row's backward error beside the
preset's own; a last row switches every key, which is the default study again and must give
its runs bit for bit. The combined effect stands beside the sum of the single ones: where
they differ, the keys act together.

- ``g2p bridge keys``: the differing keys (found by comparing the two merged configs, never
  listed by hand), with both values.
- ``g2p bridge run OUT.parquet``: every row's runs, in process, ``--jobs`` at a time; each
  row's backward errors per seed and case, with provenance.
- ``g2p bridge table OUT.parquet``: the table (mean over seeds, degrees, each row's change
  from the preset's, the sum of single changes beside the combined one).
- ``g2p bridge check OUT.parquet RESULTS``: the last row's errors against the default study's
  runs under ``RESULTS`` (their ``backward.parquet``), value for value.

A key is a leaf of the config, or a whole mapping where one side has none (a limb pose the
default leaves ``null``). A row whose switch alone gives an invalid config (a minibatch block
that no longer divides the batch), or a body MuJoCo cannot compile or simulate, is recorded
with that error instead of tracking errors.
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import polars as pl

from g2p.config import curriculum_cases

#: Keys that place results or choose the grid, not the runs: never a row of the bridge.
NOT_SCIENCE = ("results_root", "study", "seeds", "jobs", "render", "paper", "injury", "audit")
BASE = ("config/config.yaml",)
PRESET = ("config/config.yaml", "config/authors.yaml")
ALL = "all keys (the default study)"
START = "none (the authors' preset)"


@dataclass(frozen=True)
class Row:
    """One row of the bridge: the preset with ``keys`` switched to the default's values."""

    name: str
    keys: tuple[tuple[str, ...], ...]


def differing_keys(base: dict, preset: dict, prefix: tuple[str, ...] = ()
                   ) -> Iterator[tuple[str, ...]]:
    """The config keys (paths) in which ``preset`` differs from ``base``, in config order."""
    for k in dict.fromkeys([*base, *preset]):
        path = prefix + (k,)
        if not prefix and k in NOT_SCIENCE:
            continue
        a, b = base.get(k), preset.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            yield from differing_keys(a, b, path)
        elif a != b:
            yield path


def _get(cfg: dict, path: tuple[str, ...]) -> object:
    for k in path:
        cfg = cfg[k]
    return cfg


def switched(preset: dict, base: dict, keys: Sequence[tuple[str, ...]]) -> dict:
    """``preset`` with each of ``keys`` set to its value in ``base``."""
    out = copy.deepcopy(preset)
    for path in keys:
        d = out
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = copy.deepcopy(_get(base, path))
    return out


def rows(base: dict, preset: dict) -> list[Row]:
    keys = list(differing_keys(base, preset))
    return [Row(START, ()), *(Row(".".join(k), (k,)) for k in keys), Row(ALL, tuple(keys))]


def _stored_babblings(s, curriculum: str, seed: int) -> tuple[dict, object]:
    """The run's babblings and input scale as the pipeline's learning job reads them: each
    babbling through its Parquet file (float32 columns), so a row's runs are the pipeline's."""
    import tempfile

    from g2p import settings
    from g2p.body.cases import body_layout, load_case
    from g2p.body.trial import read_trial, write_trial
    from g2p.learning import curriculum as learn
    from g2p.learning.babble import babble, scaling_babble

    def stored(trial, case: str, tmp: Path):
        path = tmp / f"{case}.parquet"
        write_trial(trial, path, {}, case)
        return read_trial(path, body_layout(s.body))

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        scaling = stored(scaling_babble(s, curriculum, seed), s.learn.scaling_case, tmp)
        cases = [c.name for c in s.curriculum(curriculum)]
        babblings = {}
        for case, k, new in zip(cases, settings.repeats(cases),
                                settings.stage_babbles(s, curriculum), strict=True):
            if not new:  # an unannounced stage babbles nowhere
                continue
            trial = babble(s, load_case(s, case), seed, *settings.repeat_stream(k))
            babblings[settings.stage_key(case, k)] = stored(trial, case, tmp)
    return babblings, learn.input_scale(scaling, s.learn.touch_scale)


def _run(task: tuple) -> list[dict]:
    """One (row, seed): the run's backward errors per case (a worker process's unit)."""
    name, cfg, curriculum, task_name, configuration, seed = task
    import torch

    from g2p import settings
    from g2p.config import Configuration
    from g2p.learning.curriculum import run_curriculum

    torch.set_num_threads(1)
    s = settings.from_config(cfg)
    try:
        babblings, scale = _stored_babblings(s, curriculum, seed)
        r = run_curriculum(s, curriculum, task_name, Configuration.parse(configuration), seed,
                           babblings=babblings, scale=scale)
    except Exception as e:  # a switch alone can leave a body MuJoCo cannot compile or run
        return [{"row": name, "seed": seed, "case": None, "rmse_rad": None,
                 "lsq_rmse_rad": None, "error": f"{type(e).__name__}: {e}".replace("\n", " ")}]
    return [{"row": name, "seed": seed, "case": a.case, "rmse_rad": a.rmse_rad,
             "lsq_rmse_rad": ref.rmse_rad, "error": None}
            for a, ref in zip(r.backward, r.reference, strict=True)]


def run(out: str | Path, base_files: Sequence[str] = BASE,
        preset_files: Sequence[str] = PRESET, seeds: Sequence[int] = (0, 1, 2, 3, 4),
        curriculum: str = "E2H", task: str = "cyclical", configuration: str = "fb1-tac1-multi",
        jobs: int = 2) -> pl.DataFrame:
    """Every row's runs; writes and returns the long table (one row per row, seed and case)."""
    from concurrent.futures import ProcessPoolExecutor

    from g2p import io
    from g2p.config import ConfigError, config_hash, load

    base, preset = load(*base_files), load(*preset_files)
    every = rows(base, preset)
    records, work = [], []
    for row in every:
        cfg = switched(preset, base, row.keys)
        try:
            check.validate(cfg)
        except ConfigError as e:
            records.append({"row": row.name, "seed": None, "case": None, "rmse_rad": None,
                            "lsq_rmse_rad": None, "error": str(e)})
            continue
        work += [(row.name, cfg, curriculum, task, configuration, seed) for seed in seeds]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for got in pool.map(_run, work):
            records.extend(got)
    order = {r.name: i for i, r in enumerate(every)}
    df = (pl.DataFrame(records, schema={"row": pl.Utf8, "seed": pl.Int64, "case": pl.Utf8,
                                        "rmse_rad": pl.Float64, "lsq_rmse_rad": pl.Float64,
                                        "error": pl.Utf8})
          .with_columns(pl.col("row").replace_strict(order, return_dtype=pl.Int64)
                        .alias("order"))
          .sort("order", "seed", maintain_order=True).drop("order"))  # cases in curriculum order
    keys = [".".join(k) for k in every[-1].keys]
    io.write_parquet(df, out, io.provenance(config_hash(preset), None, stage="bridge",
                                            base=list(base_files), preset=list(preset_files),
                                            curriculum=curriculum, task=task,
                                            configuration=configuration, seeds=list(seeds),
                                            keys=keys))
    return df


def table(df: pl.DataFrame, base: dict, preset: dict, order: Sequence[str] = ()) -> str:
    """Markdown: per row, the backward error (mean over seeds, degrees) per case (in
    ``order``, then as found) and its change from the preset's; then the sum of the single
    changes beside the combined one."""
    deg = 180 / math.pi
    ok = df.filter(pl.col("error").is_null())
    found = list(dict.fromkeys(ok["case"].to_list()))
    cases = [c for c in order if c in found] + [c for c in found if c not in order]
    mean = (ok.group_by("row", "case").agg((pl.col("rmse_rad").mean() * deg).alias("deg")))
    m = {(r["row"], r["case"]): r["deg"] for r in mean.iter_rows(named=True)}
    start = {c: m[(START, c)] for c in cases}
    head = ("| switched to the default | authors' value | default's value | "
            + " | ".join(cases) + " |")
    lines = [head, "| --- " * (3 + len(cases)) + "|"]
    single = {c: 0.0 for c in cases}
    for row in rows(base, preset):
        if row.name in (START, ALL):
            av = dv = ""
        else:
            av, dv = (f"`{_get(cfg, row.keys[0])}`" for cfg in (preset, base))
        err = df.filter((pl.col("row") == row.name) & pl.col("error").is_not_null())
        if len(err):
            cells = [f"fails alone ({len(err)} of its runs): "
                     + " ".join(err["error"][0].split())[:160]]
            cells += [""] * (len(cases) - 1)
        else:
            cells = []
            for c in cases:
                v = m[(row.name, c)]
                delta = v - start[c]
                if row.name not in (START, ALL):
                    single[c] += delta
                cells.append(f"{v:.2f}" if row.name == START else f"{v:.2f} ({delta:+.2f})")
        lines.append(f"| {row.name} | {av} | {dv} | " + " | ".join(cells) + " |")
    lines.append("| sum of the single changes | | | "
                 + " | ".join(f"{single[c]:+.2f}" for c in cases) + " |")
    return "\n".join(lines) + "\n"


def check(df: pl.DataFrame, results: str | Path, curriculum: str, task: str,
          configuration: str) -> tuple[int, list[str]]:
    """(values compared, differences) of the all-keys row against the study's own runs."""
    from g2p import io

    got = df.filter(pl.col("row") == ALL)
    diffs, n = [], 0
    for seed in sorted(set(got["seed"].to_list())):
        path = Path(results) / "runs" / curriculum / task / configuration / f"seed{seed}" / (
            "backward.parquet")
        study = {r["case"]: r for r in io.read_parquet(path).iter_rows(named=True)}
        for r in got.filter(pl.col("seed") == seed).iter_rows(named=True):
            for col in ("rmse_rad", "lsq_rmse_rad"):
                n += 1
                if r[col] != study[r["case"]][col]:
                    diffs.append(f"seed {seed} {r['case']} {col}: {r[col]!r} vs "
                                 f"{study[r['case']][col]!r}")
    return n, diffs


def main(argv: list[str] | None = None) -> int:
    from g2p.config import project_file  # the defaults from any directory of the checkout

    ap = argparse.ArgumentParser(prog="g2p bridge", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("keys", "run", "table", "check"):
        p = sub.add_parser(name)
        p.add_argument("--base", nargs="+", default=[project_file(f) for f in BASE])
        p.add_argument("--preset", nargs="+", default=[project_file(f) for f in PRESET])
        if name != "keys":
            p.add_argument("out", help="the bridge's Parquet table")
        if name == "check":
            p.add_argument("results", help="the default study's results root")
        if name in ("run", "check"):
            p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
            p.add_argument("--curriculum", default="E2H")
            p.add_argument("--task", default="cyclical")
            p.add_argument("--configuration", default="fb1-tac1-multi")
            p.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    from g2p.config import load

    base, preset = load(*a.base), load(*a.preset)
    if a.command == "keys":
        for k in differing_keys(base, preset):
            print(f"{'.'.join(k)}: {_get(preset, k)!r} (default {_get(base, k)!r})")
        return 0
    if a.command == "check":
        n, diffs = check(pl.read_parquet(a.out), a.results, a.curriculum, a.task,
                         a.configuration)
        print("\n".join(diffs) or f"equal: {n} values of the all-keys row and the study's runs")
        return 1 if diffs or not n else 0
    if a.command == "run":
        run(a.out, a.base, a.preset, a.seeds, a.curriculum, a.task, a.configuration, a.jobs)
    from g2p import io

    curriculum = io.read_meta(a.out).get("curriculum")
    sys.stdout.write(table(pl.read_parquet(a.out), base, preset,
                           curriculum_cases(preset["curricula"].get(curriculum, ()))))
    return 0


if __name__ == "__main__":  # through the command line's edge: a bad config is one line
    from g2p.cli import main as g2p_main

    sys.exit(g2p_main(["bridge", *sys.argv[1:]]))
