"""Benchmarks that print their figures (speed targets live here, not in timed tests).

``g2p bench --json``: per case, the closed-loop step time with the study's controller
shape (an affine map over the full 28-input vector plus position-error feedback and touch) and
the bare ``mj_step`` time on the same controls (MuJoCo's C rollout, so the same contacts and
limits are solved), each the median of several repeats, in microseconds.
``g2p bench --loop [CASE] --json``: that closed-loop step taken apart (the C rollout,
the Python loop replaying the same controls, the compiled loop and the Python loop with the
study's controller, the controller alone; ``bench_loop``).
``g2p bench --map [CASE] [--activation tanh] --json``: the nonlinear map's closed-loop step
against the affine one on CASE (default floor; ``bench_map``): the compiled loop of a net of
the best configuration's structure (``multi``, touch), the hidden sizes of ``ann.nonlinear``
(``ann.of``) and fixed random weights, beside the study's affine loop, both with feedback and
touch on the same trajectory and steps; the median of the interleaved repeats' ratios, its
target (at most 1.15x) and whether it is met, the bare step of the case, and the ``single``
net's figures beside.
``--repeats N`` sets the interleaved repeats of the timed modes (default 7; not ``--learn``).
``g2p bench --learn --json``: one whole curriculum (best configuration, cyclical, E2H,
the config's babbling length and refinements, backward tests) on one core, in seconds.

Each also states its floor: the MuJoCo steps the work needs, priced per case at the bare
``mj_step`` time measured in the same run. ``study_steps`` counts the study the config names
(babbling per case and seed, the scaling babbling per curriculum and seed, every attempt of
every run, the backward tests of G2P and of the least-squares reference, the audit) and
``study_floor_s`` prices them over the 2 cores of the study (``--cores``), and
``study_floor_two_at_once_s`` at the bare step measured with two simulations at once (two
threads: what the study's two simultaneous jobs meet); ``learn_steps`` and
``learn_floor_s`` do the same for the one curriculum of ``--learn``, on its one core. A wall
time is then read as a ratio to its floor: what is above 1 is Python, training and start-up.
``learn_replay_floor_s`` prices the curriculum's steps exactly instead: every trial it ran,
replayed on its own controls in MuJoCo's C rollout (babbling's random activations make
costlier contacts than the task trajectory the per-case bare step is measured on), and
``learn_sim_over_replay`` is the run's simulation time over it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from collections.abc import Mapping

import mujoco
import numpy as np
from mujoco import rollout

from g2p import config as cfg_mod
from g2p import settings
from g2p.analysis.audit import audit_steps, audited_cases
from g2p.body import check
from g2p.body.cases import body_layout, load_case
from g2p.body.model import Body
from g2p.body.sim import Controller, Trial, initial_state, run_closed_loop
from g2p.learning.babble import n_steps
from g2p.learning.closed_loop import run_affine, run_nonlinear
from g2p.learning.controller import AffineController
from g2p.learning.nonlinear import ACTIVATION_CODES, NetWeights, NonlinearController
from g2p.learning.tasks import desired
from g2p.names import Layout
from g2p.settings import Settings

STUDY_CORES = 2  # what `snakemake --cores 2` (Makefile) gives the study


def study_steps(s: Settings) -> dict[str, int]:
    """MuJoCo steps of the study the config names, per case (what its jobs simulate)."""
    dt = load_case(s, s.learn.scaling_case).dt  # the quadruped's timestep, or the model's
    seeds = len(s.seeds)
    babble = n_steps(s.babble.duration_s, dt)
    steps: Counter[str] = Counter()
    babbled = {c.name for cur in s.study.curricula  # an unannounced stage babbles nowhere
               for c, new in zip(s.curriculum(cur), settings.stage_babbles(s, cur), strict=True)
               if new}
    for case in sorted(babbled):
        steps[case] += seeds * babble  # shared by every run of the seed
    steps[s.learn.scaling_case] += len(s.study.curricula) * seeds * babble
    runs = len(s.study.configurations) * seeds  # per curriculum and task
    # the runs whose learnable ceiling is tested backward too (g2p.learning.ceiling)
    ceiling = (len(s.study.configurations) * len(set(s.ceiling.seeds) & set(s.seeds))
               if isinstance(s.ceiling, settings.Ceiling) else 0)
    for cur in s.study.curricula:
        budget = settings.stage_refinements(s, cur)
        babbles = settings.stage_babbles(s, cur)
        for task in s.study.tasks:
            trial = n_steps(s.task[task].duration_s, dt)
            for stage, case in enumerate(s.curriculum(cur)):
                # refinement 0 from stage 1, but not in an unannounced stage (no babbling)
                attempts = (stage > 0 and babbles[stage]) + budget[stage] + 1
                steps[case.name] += runs * trial * attempts
            for case in s.backward_cases(cur):  # G2P's and the least-squares map's, the ceiling's
                steps[case.name] += (2 * runs + ceiling) * trial
    for case in audited_cases(s):
        steps[case] += audit_steps(s.audit, s.babble, dt)
    return dict(sorted(steps.items()))


def floor_s(steps: Mapping[str, int], mj_step_us: Mapping[str, float], cores: int) -> float:
    """Seconds the steps take at the bare ``mj_step`` time of their case, over ``cores``."""
    return sum(n * mj_step_us[c] for c, n in steps.items()) * 1e-6 / cores


def _bare_step_us(b: Body, act: np.ndarray, at_once: int = 1) -> float:
    """``mj_step`` alone on the same controls (MuJoCo's C rollout loop, no Python per step);
    with ``at_once`` > 1 that many copies run at once on as many threads (what each of the
    study's simultaneous jobs meets): the step time each of them sees."""
    s0 = initial_state(b)
    datas = [mujoco.MjData(b.model) for _ in range(at_once)]
    ctrl = np.ascontiguousarray(np.repeat(act[None], at_once, axis=0))
    t0 = time.perf_counter()
    rollout.rollout(b.model, datas, np.tile(s0, (at_once, 1)), ctrl,
                    control_spec=int(mujoco.mjtState.mjSTATE_CTRL))
    return (time.perf_counter() - t0) / len(act) * 1e6


def _study_trajectory(s: Settings, b: Body, n: int) -> tuple[np.ndarray, ...]:
    """``n`` steps of the cyclical task (q, dq, ddq), its cycle repeated as needed."""
    target = desired(s.task.cyclical, b.dt, None, b.layout)
    reps = int(np.ceil(n / len(target)))
    return tuple(np.tile(a, (reps, 1))[:n] for a in (target.q, target.dq, target.ddq))


def _study_controller(s: Settings, b: Body, n: int, W: np.ndarray) -> AffineController:
    """The study's controller shape (feedback and touch) on ``n`` steps of the cyclical task."""
    q, dq, ddq = _study_trajectory(s, b, n)
    return AffineController(W, np.full(b.layout.n_muscles, 0.5), q, dq, ddq, b.dt, True,
                            s.feedback.gains, b.layout.has_touch)


def _closed_loop(s: Settings, b: Body, n: int, W: np.ndarray) -> tuple[float, Trial]:
    ctl = _study_controller(s, b, n, W)
    t0 = time.perf_counter()
    trial = run_affine(b, ctl, n, what="benchmark")
    return (time.perf_counter() - t0) / n * 1e6, trial


def bench_steps(s: Settings, n_steps: int = 4000, repeats: int = 7,
                cases: list[str] | None = None) -> dict:
    """Closed-loop step vs bare ``mj_step`` over the same trajectory (same physics work),
    and the study's steps and floor (the study's own cases priced; with ``cases``, only
    those are measured and no study figure is given).

    The study's figures add the bare step measured two at a time (``_bare_step_us``, at_once=2)
    and the floor priced at it, ``study_floor_two_at_once_s``: on a machine where two
    simulations slow each other, that is the floor 2 cores can reach."""
    study = cases is None
    W = _bench_map(body_layout(s.body))
    out: dict = {"mj_step_us": {}, "closed_loop_step_us": {}, "ratio": {}}
    if study:
        out["mj_step_two_at_once_us"] = {}
    for case in audited_cases(s) if study else cases:
        b = load_case(s, case)
        bare, closed, two = [], [], []
        for _ in range(repeats):  # interleaved so drifts in machine load hit all alike
            us, trial = _closed_loop(s, b, n_steps, W)
            closed.append(us)
            bare.append(_bare_step_us(b, trial.act))
            if study:
                two.append(_bare_step_us(b, trial.act, at_once=STUDY_CORES))
        out["mj_step_us"][case] = float(np.median(bare))
        out["closed_loop_step_us"][case] = float(np.median(closed))
        out["ratio"][case] = out["closed_loop_step_us"][case] / out["mj_step_us"][case]
        if study:
            out["mj_step_two_at_once_us"][case] = float(np.median(two))
    if not study:
        return out
    steps = study_steps(s)
    out["study_steps"] = sum(steps.values())
    out["study_steps_by_case"] = steps
    out["study_floor_s"] = floor_s(steps, out["mj_step_us"], STUDY_CORES)
    out["study_floor_two_at_once_s"] = floor_s(steps, out["mj_step_two_at_once_us"],
                                               STUDY_CORES)
    return out


def _bench_map(layout: Layout) -> np.ndarray:
    """A fixed small random affine map over a body's inputs (the quadruped's 28; seeded: the
    same in every bench)."""
    return np.random.default_rng(0).normal(0, 0.02, size=(layout.n_muscles, layout.n_inputs))


def _replayer(act: np.ndarray) -> Controller:
    """A controller that only writes the recorded activations of each step."""
    rows = list(act)

    def replay(t: int, q: np.ndarray, touch: np.ndarray, out: np.ndarray) -> None:
        np.copyto(out, rows[t])

    return replay


def bench_loop(s: Settings, case: str = "floor", n_steps: int = 4000, repeats: int = 7) -> dict:
    """Where a closed-loop step's time goes beyond the bare step, per step in microseconds
    (medians of interleaved repeats): ``bare_us`` MuJoCo's C rollout; ``replay_us`` the same
    controls replayed through ``run_closed_loop`` (its Python step loop, the touch copy, the
    state read and the trial's arrays, with a controller that only copies a row); ``closed_us``
    the study's loop, compiled with its affine controller (``g2p.learning.closed_loop``);
    ``python_closed_us`` the same controller's ``step`` called from the Python loop;
    ``controller_us`` that ``step`` alone on the recorded angles and touch. The replay and
    the Python loop must give the compiled loop's trial bit for bit (the same physics work),
    or this raises."""
    b = load_case(s, case)
    W = _bench_map(b.layout)
    res: dict[str, list[float]] = {k: [] for k in ("bare_us", "replay_us", "closed_us",
                                                   "python_closed_us", "controller_us")}
    for _ in range(repeats):
        us, trial = _closed_loop(s, b, n_steps, W)
        res["closed_us"].append(us)
        ctl = _study_controller(s, b, n_steps, W)
        t0 = time.perf_counter()
        slow = run_closed_loop(b, ctl.step, n_steps, what="benchmark (Python loop)")
        res["python_closed_us"].append((time.perf_counter() - t0) / n_steps * 1e6)
        if not np.array_equal(slow.qpos, trial.qpos):
            raise RuntimeError(f"the Python loop and the compiled loop differ on {case!r}")
        replay = _replayer(trial.act)
        t0 = time.perf_counter()
        again = run_closed_loop(b, replay, n_steps, what="benchmark replay")
        res["replay_us"].append((time.perf_counter() - t0) / n_steps * 1e6)
        if not np.array_equal(again.qpos, trial.qpos):
            raise RuntimeError(f"replaying the closed loop's controls on {case!r} gave another "
                               "trial: the loop's timings would not be of the same work")
        res["bare_us"].append(_bare_step_us(b, trial.act))
        ctl = _study_controller(s, b, n_steps, W)
        qs, touches, out = list(trial.q), list(trial.touch), np.empty(b.layout.n_muscles)
        t0 = time.perf_counter()
        for t in range(n_steps):
            ctl.step(t, qs[t], touches[t], out)
        res["controller_us"].append((time.perf_counter() - t0) / n_steps * 1e6)
    out_: dict = {"case": case, "n_steps": n_steps, "repeats": repeats}
    out_.update({k: float(np.median(v)) for k, v in res.items()})
    out_["min_us"] = {k: float(min(v)) for k, v in res.items()}
    return out_


#: ``--map``'s target: the nonlinear closed-loop step at most this times the affine one.
MAP_TARGET_RATIO = 1.15
#: The hidden activations ``--map`` can time (the nonlinear ones).
MAP_ACTIVATIONS = tuple(a for a in ACTIVATION_CODES if a != "linear")


def _bench_net(s: Settings, b: Body, n: int, activation: str, ann: str) -> NetWeights:
    """A fixed random nonlinear net of the study's hidden sizes for ``activation``
    (``ann.of``), ``ann`` structure with touch: ``InverseMap``'s own initialisation from seed
    0 (the same in every bench), the inputs scaled by the spread of the ``n`` steps of the
    cyclical task, the output biases 0.5 (the affine bench map's bias)."""
    import torch

    from g2p.learning.net import InverseMap, NetSpec, input_scale

    a = s.ann.of(activation)
    spec = NetSpec(ann=ann, tactile=True, hidden_single=a.hidden_single,
                   hidden_multi=a.hidden_multi, layout=b.layout, activation=activation)
    q, dq, ddq = _study_trajectory(s, b, n)
    model = InverseMap(spec, input_scale(np.hstack([q, dq, ddq, np.zeros((n, b.layout.n_touch))])),
                       seed=0)
    with torch.no_grad():
        model.b2.fill_(0.5)
    return NetWeights.of(model)


def _nonlinear_controller(s: Settings, b: Body, n: int, net: NetWeights) -> NonlinearController:
    """The nonlinear net's controller, feedback and touch on, on ``_study_controller``'s ``n``
    steps of the cyclical task with the config's gains."""
    q, dq, ddq = _study_trajectory(s, b, n)
    return NonlinearController(net, q, dq, ddq, b.dt, True, s.feedback.gains, True)


def _timed_loop(b: Body, ctl: AffineController | NonlinearController,
                n: int) -> tuple[float, Trial]:
    """The compiled closed loop of a fresh controller: per-step microseconds and the trial."""
    run = run_affine if isinstance(ctl, AffineController) else run_nonlinear
    t0 = time.perf_counter()
    trial = run(b, ctl, n, what="benchmark")
    return (time.perf_counter() - t0) / n * 1e6, trial


def bench_map(s: Settings, case: str = "floor", activation: str = "tanh", n_steps: int = 4000,
              repeats: int = 7, single: bool = True) -> dict:
    """The nonlinear map's closed-loop step against the affine one, per step in microseconds.

    A: the study's affine closed loop (``run_affine`` with ``_study_controller``'s shape, as
    ``_closed_loop``: feedback and touch). B: the compiled closed loop of a nonlinear net
    (``run_nonlinear``) of the best configuration's structure, ``multi`` with touch, its
    hidden sizes and ``activation`` from ``ann.of(activation)``, fixed random weights
    (``_bench_net``), feedback gains from the config, the same desired trajectory and steps.
    Every controller is built first, then both loops are warmed up (numba's compile or cache
    load); then each repeat times A then B, B then A the next (and, with ``single``, the
    ``single`` net C after B). ``ratio`` is the median of the repeats' B/A (``ratios``),
    ``affine_step_us`` and ``nonlinear_step_us`` the sides' medians; ``mj_step_us`` the bare
    step on A's controls (``_bare_step_us``, the floor), ``mj_step_nonlinear_us`` on B's (the
    two maps' controls differ, and so may their contacts' cost); ``min_us`` each side's
    fastest repeat and ``ratio_of_minima`` their ratio (what a busy host's preemptions
    disturb least); ``ratio_over_floor`` is B/A with each side read over its own bare step
    (the physics priced out: the controllers' and loops' share). Every repeat must give each
    side's warm-up trial bit for bit (the same work), or this raises."""
    b = load_case(s, case)
    W = _bench_map(b.layout)
    a = s.ann.of(activation)
    nets = {"nonlinear": _bench_net(s, b, n_steps, activation, "multi")}
    if single:
        nets["single"] = _bench_net(s, b, n_steps, activation, "single")
    make = {"affine": lambda: _study_controller(s, b, n_steps, W)}
    make.update({k: (lambda net=net: _nonlinear_controller(s, b, n_steps, net))
                 for k, net in nets.items()})
    # Every controller is built before the first timed loop: the affine one's feed-forward
    # (one matrix product) leaves OpenBLAS's threads spinning after it, which on a busy host
    # slowed the loop timed right after by 20-30 %.
    ctls = {k: [new() for _ in range(repeats + 1)] for k, new in make.items()}
    first = {k: _timed_loop(b, c[0], n_steps)[1] for k, c in ctls.items()}  # the warm-up
    times: dict[str, list[float]] = {k: [] for k in ctls}
    bare: dict[str, list[float]] = {"affine": [], "nonlinear": []}
    for r in range(repeats):
        for k in list(ctls) if r % 2 == 0 else list(reversed(ctls)):
            us, trial = _timed_loop(b, ctls[k][r + 1], n_steps)
            if not np.array_equal(trial.q, first[k].q):
                raise RuntimeError(f"the {k} closed loop gave another trial on repeat {r}")
            times[k].append(us)
        for k in bare:
            bare[k].append(_bare_step_us(b, first[k].act))
    med = {k: float(np.median(v)) for k, v in times.items()}

    def ratios(k: str) -> list[float]:
        return [x / y for x, y in zip(times[k], times["affine"], strict=True)]

    out: dict = {"case": case, "activation": activation, "structure": "multi",
                 "hidden_single": a.hidden_single, "hidden_multi": a.hidden_multi,
                 "n_steps": n_steps, "repeats": repeats,
                 "steps": {k: len(first[k].act) for k in ("affine", "nonlinear")},
                 "affine_step_us": med["affine"], "nonlinear_step_us": med["nonlinear"],
                 "ratio": float(np.median(ratios("nonlinear"))), "ratios": ratios("nonlinear"),
                 "mj_step_us": float(np.median(bare["affine"])),
                 "mj_step_nonlinear_us": float(np.median(bare["nonlinear"])),
                 "target_ratio": MAP_TARGET_RATIO}
    out["meets_target"] = bool(out["ratio"] <= MAP_TARGET_RATIO)
    out["min_us"] = {k: float(min(v)) for k, v in times.items()}
    out["ratio_of_minima"] = out["min_us"]["nonlinear"] / out["min_us"]["affine"]
    out["affine_over_floor"] = out["affine_step_us"] / out["mj_step_us"]
    out["nonlinear_over_floor"] = out["nonlinear_step_us"] / out["mj_step_nonlinear_us"]
    out["ratio_over_floor"] = out["nonlinear_over_floor"] / out["affine_over_floor"]
    if single:
        out["single"] = {"hidden": a.hidden_single, "steps": len(first["single"].act),
                         "nonlinear_step_us": med["single"],
                         "ratio": float(np.median(ratios("single")))}
    return out


def map_line(res: dict) -> str:
    """``bench_map``'s figures in one readable line."""
    verdict = "met" if res["meets_target"] else "missed"
    line = (f"{res['case']}, {res['activation']} multi (hidden {res['hidden_multi']}): "
            f"nonlinear {res['nonlinear_step_us']:.1f} us a step, affine "
            f"{res['affine_step_us']:.1f} us, ratio {res['ratio']:.3f} (target "
            f"{res['target_ratio']}: {verdict}); bare mj_step {res['mj_step_us']:.1f} us "
            f"({res['mj_step_nonlinear_us']:.1f} on the nonlinear controls; ratio over "
            f"each one's bare step {res['ratio_over_floor']:.3f})")
    if "single" in res:
        line += (f"; single (hidden {res['single']['hidden']}): "
                 f"{res['single']['nonlinear_step_us']:.1f} us, ratio "
                 f"{res['single']['ratio']:.3f}")
    return line + f"; medians of {res['repeats']} repeats of {res['n_steps']} steps"


def bench_learn(s: Settings, seed: int = 0) -> dict:
    """One curriculum in process, then the bare ``mj_step`` time of its cases (same run)."""
    import torch

    from g2p.learning.curriculum import run_curriculum

    torch.set_num_threads(1)
    conf = cfg_mod.Configuration(feedback=True, tactile=True, ann="multi")
    t0 = time.perf_counter()
    curriculum = "E2H"
    r = run_curriculum(s, curriculum, "cyclical", conf, seed)
    total = time.perf_counter() - t0
    bare = bench_steps(s, cases=sorted(r.timing.steps), n_steps=2000, repeats=3)["mj_step_us"]
    floor = floor_s(r.timing.steps, bare, 1)
    replay = _replay_floor_s(s, curriculum, seed, r)
    return {"learn_total_s": total, "learn_sim_s": r.timing.sim_s,
            "learn_train_s": r.timing.train_s, "learn_steps": sum(r.timing.steps.values()),
            "learn_steps_by_case": r.timing.steps, "learn_floor_s": floor,
            "learn_ratio": total / floor, "mj_step_us": bare,
            "learn_replay_floor_s": replay, "learn_sim_over_replay": r.timing.sim_s / replay,
            "configuration": conf.name,
            "backward_rmse_deg": {a.case: float(np.degrees(a.rmse_rad)) for a in r.backward}}


def _replay_floor_s(s: Settings, curriculum: str, seed: int, r) -> float:
    """The curriculum's own steps in MuJoCo's C rollout: every trial it simulated (its
    babblings, made again from their seeds, its attempts and backward tests) replayed open
    loop on the controls it applied, so each step is priced at its own physics (a babbling
    step makes costlier contacts than a task step). Checked against the run's step count."""
    from g2p.learning.babble import babble, scaling_babble

    bodies = {c: load_case(s, c) for c in r.timing.steps}
    trials = [(s.learn.scaling_case, scaling_babble(s, curriculum, seed))]
    trials += [(c.name, babble(s, bodies[c.name], seed)) for c in s.curriculum(curriculum)]
    trials += [(a.case, a.trial) for a in (*r.forward, *r.backward, *r.reference)
               if a.trial is not None]
    steps = Counter()
    total = 0.0
    for case, trial in trials:
        steps[case] += len(trial.act)
        total += _bare_step_us(bodies[case], trial.act) * len(trial.act) / 1e6
    if dict(steps) != dict(r.timing.steps):
        raise RuntimeError(f"replayed steps {dict(steps)} are not the run's {r.timing.steps}")
    return total


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="g2p bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", nargs="+", default=[cfg_mod.project_file(cfg_mod.DEFAULT_CONFIG)],
                    help="config files, merged in order (default: the checkout's "
                         "config/config.yaml, from any directory)")
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--learn", action="store_true", help="benchmark one whole curriculum")
    which.add_argument("--loop", metavar="CASE", nargs="?", const="floor",
                       help="where a closed-loop step's time goes, on CASE (default floor)")
    which.add_argument("--map", metavar="CASE", nargs="?", const="floor",
                       help="the nonlinear net's closed-loop step against the affine one, on "
                       f"CASE (default floor; target {MAP_TARGET_RATIO}x)")
    ap.add_argument("--activation", choices=MAP_ACTIVATIONS,
                    help="--map: the nonlinear net's hidden units (default tanh)")
    ap.add_argument("--repeats", type=int,
                    help="interleaved repeats of the timed benchmarks (default 7; not --learn)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.activation is not None and args.map is None:
        ap.error("--activation: only with --map")
    if args.repeats is not None and (args.learn or args.repeats < 1):
        ap.error("--repeats: a positive number, not with --learn")
    repeats = {} if args.repeats is None else {"repeats": args.repeats}
    s = check.load(*args.config)
    for flag, case in (("--loop", args.loop), ("--map", args.map)):
        if case is not None and case not in s.cases:
            ap.error(f"{flag}: no case {case!r} in the config (cases: {', '.join(s.cases)})")
    if args.map is not None:
        res = bench_map(s, args.map, args.activation or "tanh", **repeats)
        print(json.dumps(res) if args.json else map_line(res))
        return
    res = (bench_learn(s) if args.learn else bench_loop(s, args.loop, **repeats)
           if args.loop is not None else bench_steps(s, **repeats))
    print(json.dumps(res, indent=None if args.json else 2))

if __name__ == "__main__":  # through the command line's edge: a bad config is one line
    from g2p.cli import main as g2p_main

    sys.exit(g2p_main(["bench", *sys.argv[1:]]))
