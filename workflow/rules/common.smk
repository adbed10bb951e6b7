# Shared by every rule: config validation, the study grid, paths, per-job config subsets.

import os
import sys

from snakemake.logging import logger
from snakemake.utils import min_version

import g2p.analysis.audit as g2p_audit
import g2p.body.cases as g2p_body
import g2p.config as g2pcfg
import g2p.body.mjcf as g2p_mjcf
import g2p.settings as g2p_settings
import g2p.analysis.stats as g2p_stats
from g2p.pipeline import reporting, runlock, scheduling
from g2p.pipeline.codehash import script_hash
from g2p.pipeline.invocation import command_line
from g2p.config import ACTIVATIONS, ANNS, DATA_POLICIES, POLICY_PARAMETER, Configuration
from g2p.config import curriculum_cases, stage_babbles
from g2p.pipeline.planning import alone_seeds, seed_job_rule, seed_jobs
from g2p.settings import TASKS, repeats, stage_key
from g2p.body.check import validate as validate_config
from g2p.video import report_labels

min_version("9.0")


# The one validation: the JSON schema plus the cross-references, with messages naming the key,
# the value and what is allowed (Snakemake's own validate() would print the whole schema). A
# bad config ends the run here with that one line (g2p.config.error_line), not a traceback.
try:
    validate_config(config)
except g2pcfg.ConfigError as err:
    print(g2pcfg.error_line(err), file=sys.stderr)
    sys.exit(1)

# One executing run per results root, for the whole life of Snakemake's head process
# (g2p.pipeline.runlock): a second one of the same root fails here at once (another preset's
# runs beside it); holding it, the stale Snakemake locks of that root's killed run are removed,
# and the profile's rerun-incomplete resumes. Job processes re-parse this file (cluster and
# group jobs) and must not take it.
if workflow.is_main_process and runlock.executes(sys.argv[1:]):
    RUN_LOCK = runlock.hold(config["results_root"], os.getcwd())

# Snakemake's scheduler arms one more one-second re-evaluation timer each round while jobs
# wait, so rounds pile up (a third of a core in the full study); keep one pending
# (g2p.pipeline.scheduling, snakemake/snakemake#3955).
if workflow.is_main_process and not scheduling.one_pending_reevaluation():
    logger.warning("g2p.pipeline.scheduling: this Snakemake's scheduler has no "
                   f"{scheduling.METHOD}; its re-evaluation timers are left as they are")

# The command line of this run as typed, for the pages that print it (summary.md): a param of
# a type Snakemake's params rerun trigger leaves out (g2p.pipeline.invocation).
COMMAND = command_line(sys.argv, workflow.is_main_process)

SEEDS = config["seeds"]
# The seeds one babbling, learning or backward job runs in turn (g2p.pipeline.jobs.seed_chunks).
SEEDS_PER_JOB = config["jobs"]["seeds_per_job"]
CURRICULA = config["study"]["curricula"]
TASKS = config["study"]["tasks"]
CASES = sorted({c for cur in CURRICULA for c in curriculum_cases(config["curricula"][cur])})
# The cases the study runs, in the config's order (and the scaling case): what a job sees of
# `cases:`, so that a case outside the study (the default config's injured bodies, run by
# config/injury.yaml) changes none of the study's jobs.
STUDY_CASES = [c for c in config["cases"] if c in {*CASES, config["learn"]["scaling_case"]}]
# What of the body the statistics need (g2p.analysis.stats.body_comparisons): its limbs and whether it
# senses touch. The quadruped has 4 and does; a body of one limb or without touch sensors has
# the paper's comparisons it can have, the others reported as untested on it.
_SETTINGS = g2p_settings.from_config(config)
CONFIGURATIONS = [c.name for c in _SETTINGS.study.configurations]
# The map forms of the study's configurations (linear: the paper's affine map; a nonlinear
# map has no affine export, so its backward test runs the net of its checkpoint, model.pt).
MAP_FORMS = list(dict.fromkeys(c.activation for c in _SETTINGS.study.configurations))
_LAYOUT = g2p_body.body_layout(_SETTINGS.body)
# The data policies of the study's configurations (keep_all: the paper's, every row).
POLICIES = list(dict.fromkeys(c.data for c in _SETTINGS.study.configurations))
# With more than one map form, the statistics compare the forms too (g2p.analysis.stats.map_comparisons);
# with more than one data policy, each comparison runs within each policy and the policies are
# compared (g2p.analysis.stats.policy_comparisons).
BODY_FACTS = {
    "limbs": _LAYOUT.n_limbs,
    "touch": _LAYOUT.has_touch,
    **({"maps": MAP_FORMS} if len(MAP_FORMS) > 1 else {}),
    **({"policies": POLICIES} if len(POLICIES) > 1 else {}),
}
# The best configuration (the paper's comparison d) in each map form of the study: the
# configurations the limits page reports first.
_BEST = next(c for c in g2p_stats.body_comparisons(_LAYOUT.n_limbs, _LAYOUT.has_touch)[0]
             if c.name == "best_vs_worst").level_a.filters
BEST_CONFIGURATIONS = [
    n
    for n in (Configuration(**_BEST, activation=f).name for f in MAP_FORMS)
    if n in CONFIGURATIONS
]
# The seeds whose runs get the learnable-ceiling reference (g2p.learning.ceiling; `ceiling.seeds`).
CEILING_SEEDS = [s for s in SEEDS if s in config.get("ceiling", {}).get("seeds", [])]
# An MJCF body's compiled model, hashed (g2p.body.mjcf.model_digest), and the code that reads it
# (g2p.body.mjcf, which the quadruped's jobs never run): part of every job's config subset that
# holds `body`, so a changed model file or loader reruns what simulates the body. None for the
# quadruped, whose config holds every number of it.
_MJCF = _SETTINGS.body.mjcf
MODEL_DIGEST = None if _MJCF is None else "-".join(
    (g2p_mjcf.model_digest(_MJCF), script_hash(g2p_mjcf.__file__).digest))
# The cases the body audit covers (g2p.analysis.audit.audited_cases): every case of the quadruped, an
# MJCF body's study cases only.
AUDIT_CASES = g2p_audit.audited_cases(_SETTINGS)
ROOT = config["results_root"]
# (chunk, the seeds its job runs) of each babbling, learning and backward job: a chunk's seeds
# in one job, except the seeds whose files the command line names one by one (a run's
# backward.parquet: g2p.pipeline.planning), each in a job of its own.
SEED_JOBS = seed_jobs(
    SEEDS, SEEDS_PER_JOB, alone_seeds(sys.argv[1:], ROOT, workflow.is_main_process)
)


def seed_params(chunk, seeds):
    """The ``seeds`` param of the job running ``seeds`` of ``chunk``. A seed run alone keeps
    its chunk's list as a param (``chunk``) and gets its own from a function of the output,
    which Snakemake leaves out of its params rerun trigger: it compares the set of param
    values, so a run made alone and the same run made in its chunk are up to date for each
    other, and the default study's params are as they were."""
    if seeds == chunk:
        return {"seeds": chunk}
    return {"seeds": lambda wildcards, output, seeds=seeds: seeds, "chunk": chunk}


def chunk_rest(paths, chunk, seeds):
    """The input ``chunk_rest`` of the job running ``seeds`` of ``chunk`` (none when it runs the
    whole chunk): the inputs its chunk's other seeds have on disk (``paths(wildcards, seed)``).
    Snakemake reruns a job whose set of input files changed, and a run made in its chunk
    recorded the chunk's: so a finished study's run asked for alone is up to date, and one
    made alone on a fresh tree does not wait for the other seeds' babblings."""
    others = [s for s in chunk if s not in seeds]
    if not others:
        return {}
    return {"chunk_rest": lambda w: [
        p for s in others for p in paths(w, s) if os.path.exists(p)
    ]}


RUN = os.path.join(ROOT, "runs", "{curriculum}", "{task}", "{configuration}", "seed{seed}")


wildcard_constraints:
    curriculum="[A-Za-z0-9_]+",
    task="|".join(TASKS),
    configuration="fb[01]-tac[01]-(" + "|".join(ANNS) + ")(-(" + "|".join(ACTIVATIONS[1:])
    + "))?(-(" + "|".join(DATA_POLICIES[1:]) + "))?",
    seed=r"\d+",
    case="|".join(config["cases"]),


# `--report` of a stopped run (g2p.pipeline.reporting): the target rules keep only the finished jobs'
# files, so the report holds all of them, builds nothing and fails on no missing file.
REPORTING = reporting.builds_report(sys.argv[1:])


def target_groups(groups):
    """The input of a target rule, from ``groups`` (each the files one job writes together).

    In a report build, a function of the finished groups, called as the DAG is built; the first
    file of each group it leaves out goes to ``config["report_pending"]`` (only then: the jobs'
    config hash is taken at parse time), which the report's front page lists as not run yet."""
    groups = [tuple(g) for g in groups]
    if not REPORTING:
        return reporting.flat(groups)

    def finished_targets(wildcards):
        done, pending = reporting.split(groups)
        listed = config.setdefault("report_pending", [])
        listed += [g[0] for g in pending if g[0] not in listed]
        return reporting.flat(done)

    return finished_targets


def results(path):
    """``path`` under this config's results root (presets keep their outputs apart)."""
    return os.path.join(ROOT, path)


def logs(path):
    """The log file ``path`` of a job, under the results root's ``logs/``."""
    return os.path.join(ROOT, "logs", path)


def case_subset(names):
    """The `cases:` entries of `names`, in the config's order."""
    return {c: spec for c, spec in config["cases"].items() if c in names}


def job_cases(case=None, curriculum=None):
    """The study's cases a job holds in its `cases`: all of them, but a case's body change
    (`cases.<c>.body`) only in the jobs that run that case (its own babblings, its curricula's
    jobs, and every job when it is the scaling case): the other jobs hold the case without it,
    as it was before, so adding or changing a body change reruns exactly that case's jobs.
    The default study has no such change: its jobs' params stay."""
    if case is not None:
        runs = {case}
    elif curriculum is not None:
        runs = {*curriculum_cases(config["curricula"][curriculum]),
                config["learn"]["scaling_case"]}
    else:
        runs = None
    return {
        c: spec if runs is None or c in runs else {k: v for k, v in spec.items() if k != "body"}
        for c, spec in case_subset(STUDY_CASES).items()
    }


def sections(*names, curriculum=None, case=None):
    """The config subset a job depends on: its params, so a change reruns only its dependants.

    `cases` holds only the study's cases (STUDY_CASES), the body changes only of those the job
    runs (`case`, or `curriculum`'s: job_cases); `learn` has no `data` (the data policy: a
    learning job's own, `learn_section`)."""
    out = {n: config[n] for n in names}
    if "learn" in out:
        out["learn"] = {k: v for k, v in out["learn"].items() if k != "data"}
    if "body" in out and MODEL_DIGEST is not None:
        out["body_model"] = MODEL_DIGEST
    if "cases" in out:
        out["cases"] = job_cases(case, curriculum)
    if curriculum is not None:
        out["curricula"] = {curriculum: config["curricula"][curriculum]}
    return out


# Each study curriculum's refinements, stage by stage (g2p.settings.stage_refinements):
# `learn.refinements`, except the injury study's stages from the onset on when
# `injury.refinements` is set. Read from the whole config here, since a learning job's subset
# holds neither the injury section nor the other curriculum of the pair.
STAGE_REFINEMENTS = {
    cur: g2p_settings.stage_refinements(
        g2p_settings.from_config(
            {k: config[k] for k in ("learn", "curricula", "cases", "injury") if k in config}
        ),
        cur,
    )
    for cur in CURRICULA
}


def refinement_budget(curriculum):
    """The learning job's entry for a curriculum with a stage whose budget is not
    `learn.refinements` (`stage_refinements`, read by g2p.pipeline.jobs.learn_job); none
    otherwise, so the default study's jobs and an injury study without the setting keep their
    config subset (and their results) as they were."""
    budget = STAGE_REFINEMENTS[curriculum]
    if set(budget) <= {config["learn"]["refinements"]}:
        return {}
    return {"stage_refinements": list(budget)}


def ann_section(configuration):
    """A learning job's `ann`: a linear map's without `ann.nonlinear` (numbers it never
    reads), so changing a nonlinear net's settings reruns the nonlinear runs only."""
    ann = dict(config["ann"])
    if Configuration.parse(configuration).linear:
        ann.pop("nonlinear", None)
    return ann


def learn_section(configuration):
    """A learning job's `learn`: without `data` for a configuration of the paper's policy
    (`keep_all`), with its own policy and that policy's one number otherwise, so a changed
    window or half-life reruns exactly the runs of that policy."""
    learn = {k: v for k, v in config["learn"].items() if k != "data"}
    policy = Configuration.parse(configuration).data
    if policy == "keep_all":
        return learn
    key = POLICY_PARAMETER[policy]
    return {**learn, "data": {"policy": policy, key: config["learn"]["data"][key]}}


def is_nonlinear(configuration):
    return not Configuration.parse(configuration).linear


def code(script):
    """The hash of the library code a rule's job runs (``g2p.pipeline.codehash``), one of its params:
    a change to a module it imports reruns it and its dependants; comments, docstrings and
    tests rerun nothing. (Snakemake itself also reruns a rule when its script changes.)"""
    return script_hash(os.path.join(workflow.basedir, "workflow", "scripts", script)).digest


def run_paths(name):
    """`name` of every run of the study grid."""
    return expand(
        os.path.join(RUN, name),
        curriculum=CURRICULA,
        task=TASKS,
        configuration=CONFIGURATIONS,
        seed=SEEDS,
    )


def chunk_paths(pattern, chunk):
    """``pattern`` (a path with ``{seed}`` and other wildcards) for each seed of a chunk."""
    return [pattern.replace("{seed}", str(seed)) for seed in chunk]


def stage_babblings(curriculum, seed):
    """The babbling of every stage of a curriculum that babbles, in order (a repeated case: its
    own); an unannounced stage (`{case: weak, babble: false}`) has none."""
    entries = config["curricula"][curriculum]
    order = curriculum_cases(entries)
    return [
        results(f"babble/{stage_key(c, k)}/seed{seed}.parquet")
        for c, k, e in zip(order, repeats(order), entries)
        if stage_babbles(e)
    ]


# --- videos (workflow/rules/videos.smk) ---

VIDEOS = os.path.join(ROOT, "videos", "{curriculum}", "{task}", "{configuration}", "seed{seed}")
PAIRS = os.path.join(ROOT, "videos", "{curriculum}", "{task}", "{left}-vs-{right}", "seed{seed}")
VIDEO_SECTIONS = ("body", "cases", "learn", "render")


def video_labels(video):
    """The report's labels of a video's page (``video``) or filmstrip, read from its info file
    once it exists (g2p.video.report_labels: why they differ in the label "video")."""
    def labels(wildcards, output):
        return report_labels(output.info, video=video)
    return labels


def video_outputs(base, caption):
    """The MP4, its HTML page and filmstrip (both in the report) and its labels file."""
    flag = dict(caption=caption, category="Videos", subcategory="{task}, {curriculum}, seed {seed}")
    return dict(mp4=f"{base}.mp4", html=report(f"{base}.html", labels=video_labels(True), **flag),
                png=report(f"{base}.png", labels=video_labels(False), **flag), info=f"{base}.json")


def _side(side, name):
    """Input ``name`` of one side of a backward pair (``left`` or ``right`` configuration)."""
    def path(w):
        fmt = dict(curriculum=w.curriculum, task=w.task, configuration=getattr(w, side),
                   seed=w.seed, case=w.case)
        return {"mp4": f"{VIDEOS}/{{case}}.mp4", "info": f"{VIDEOS}/{{case}}.json",
                "trials": f"{RUN}/backward_trials.parquet"}[name].format(**fmt)
    return path


def videos_targets():
    """`render.videos`'s selection, every task of the study: each configuration's backward
    trial and learning pair per case, and best against worst per case; one group (page and
    filmstrip, both in the report) per video."""
    v = config["render"]["videos"]
    out = []
    for task in TASKS:
        fmt = dict(curriculum=v["curriculum"], task=task, seed=v["seed"])
        for case in curriculum_cases(config["curricula"][v["curriculum"]]):
            for conf in (v["best"], v["worst"]):
                base = VIDEOS.format(configuration=conf, **fmt)
                out += [(f"{base}/{case}.html", f"{base}/{case}.png"),
                        (f"{base}/{case}-learning.html", f"{base}/{case}-learning.png")]
            base = PAIRS.format(left=v["best"], right=v["worst"], **fmt)
            out += [(f"{base}/{case}.html", f"{base}/{case}.png")]
    return out
