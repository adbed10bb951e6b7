"""Videos of recorded trials: the body replayed from its per-step generalized positions.

Rendering (never stepping the physics) is ``g2p.video.render``; the MP4, HTML and filmstrip
files and the side-by-side pairs are ``g2p.video.media``. This module makes a clip of one
recorded trial, renders clips and pairs for the pipeline's video jobs, and is the command line.

Command line: ``g2p video TRIALS.parquet --case floor --stage 1 --refinement 1
-o out.mp4`` (``--backward`` for a backward-test file; ``--html``, ``--filmstrip``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from g2p import io
from g2p.settings import Settings
from g2p.video.media import (
    filmstrip_step,
    html_page,
    iter_mp4,
    keep_filmstrip,
    pair_frames,
    plot_strip,
    write_filmstrip,
    write_mp4,
)
from g2p.video.render import (
    Recording,
    RenderUnavailable,
    ReplayError,
    check_gl,
    load_recording,
    render_model,
    replay_frames,
)

# --- what a job or the command line does --------------------------------------------------------

@dataclass(frozen=True)
class Clip:
    """A rendered trial: its recording and the words that name it."""

    recording: Recording
    configuration: str
    rmse_deg: float | None

    @property
    def title(self) -> str:
        err = "" if self.rmse_deg is None else f", RMSE {self.rmse_deg:.2f} deg"
        return f"{self.configuration}, {self.recording.case}, {self.recording.what}{err}"

    def info(self) -> dict:
        return {"configuration": self.configuration, "case": self.recording.case,
                "trial": self.recording.what, "stage": self.recording.stage,
                "refinement": self.recording.refinement,
                "rmse_deg": None if self.rmse_deg is None else round(self.rmse_deg, 3)}


def clip(settings: Settings, rec: Recording, configuration: str) -> Clip:
    return Clip(rec, configuration, rec.rmse_deg(settings.learn.error_window))


def _caption(title: str, what: str) -> str:
    return (f"{title}. {what} Replayed from the recorded generalized positions (the physics is "
            "not stepped again); the camera tracks the torso; RMSE over the 8 joint angles on "
            "the last half of the trial.")


def render_clip(settings: Settings, c: Clip, mp4: str | Path, html_path: str | Path | None,
                png: str | Path | None) -> int:
    """One trial as MP4, and optionally its HTML page and filmstrip; returns the frame count."""
    r = settings.render
    model = render_model(settings, c.recording.case)
    picks: list[tuple[int, np.ndarray]] = []
    frames = keep_filmstrip(replay_frames(model, r, c.recording), filmstrip_step(r.fps, r),
                            picks)
    n = write_mp4(mp4, frames, r.fps, r.crf, r.preset)
    if html_path is not None:
        io.write_text(html_path, html_page(mp4, c.title, _caption(c.title, "One trial.")))
    if png is not None:
        write_filmstrip(png, picks, r.fps, r, c.title)
    return n


def render_pair(settings: Settings, left: Clip, right: Clip, left_mp4: str | Path,
                right_mp4: str | Path, mp4: str | Path, html_path: str | Path | None,
                png: str | Path | None, what: str) -> int:
    """Two rendered trials side by side, each over its leg plot with a moving cursor."""
    r = settings.render
    strips = (plot_strip(left.recording, r, left.title), plot_strip(right.recording, r,
                                                                       right.title))
    a, _ = iter_mp4(left_mp4)
    b, _ = iter_mp4(right_mp4)
    picks: list[tuple[int, np.ndarray]] = []
    frames = keep_filmstrip(pair_frames(a, b, strips, r.fps), filmstrip_step(r.fps, r), picks)
    n = write_mp4(mp4, frames, r.fps, r.crf, r.preset)
    title = f"{left.title} | {right.title}"
    if html_path is not None:
        io.write_text(html_path, html_page(mp4, title, _caption(title, what)))
    if png is not None:
        write_filmstrip(png, picks, r.fps, r, title.replace(" | ", "\n"))
    return n


def write_info(path: str | Path, info: dict) -> None:
    io.write_text(path, json.dumps(info, indent=1) + "\n")


def report_labels(info_path: str | Path, video: bool = True) -> dict[str, str]:
    """The report's labels of a video's page (``video``) or its filmstrip: configuration, case,
    trial, error (from its info file), and last "video", ``yes`` or ``no``.

    A pair's labels join its two sides with `` | ``. Snakemake's report (9.27.1) shows a
    subcategory as one row per distinct labels, and makes a switch of a label that is not the
    first, has two values and each on half of the entries; a row then needs an entry for each
    value. Without "video" the page and filmstrip of a video had the same labels, so one hid
    the other, and with two cases in a curriculum "case" became the switch, leaving rows with
    no entry, on which the report's page failed ("reading 'mime_type'"). With it, every
    video's page and filmstrip make "video" such a label, on both sides of each row: the
    switch between a video and its filmstrip, or, with another such label, no switch and one
    row per file.
    """
    info = json.loads(Path(info_path).read_text())
    sides = [info["left"], info["right"]] if "left" in info else [info]

    def err(x: dict) -> str:
        return "n/a" if x["rmse_deg"] is None else f"{x['rmse_deg']:.2f}"

    return {"configuration": " | ".join(x["configuration"] for x in sides),
            "case": " | ".join(dict.fromkeys(x["case"] for x in sides)),
            "trial": " | ".join(x["trial"] for x in sides),
            "RMSE (deg)": " | ".join(err(x) for x in sides),
            "video": "yes" if video else "no"}


def main(argv: Sequence[str] | None = None) -> int:
    from g2p import settings as settings_mod
    from g2p.config import DEFAULT_CONFIG, error_line, project_file

    p = argparse.ArgumentParser(prog="g2p video", description=(
        "Render one recorded trial (a stage's trials.parquet or a run's backward_trials.parquet) "
        "as an H.264 MP4, replayed from its generalized positions."))
    p.add_argument("trials", help="trials file (stages/stage{k}-{case}/trials.parquet or "
                                  "backward_trials.parquet)")
    p.add_argument("--case", required=True, help="the case to replay (e.g. floor)")
    p.add_argument("--stage", type=int, help="stage of the attempt (attempt files)")
    p.add_argument("--refinement", type=int,
                   help="refinement of the attempt (attempt files; -1: the last)")
    p.add_argument("--backward", action="store_true",
                   help="the file is a backward test: one trial per case")
    p.add_argument("-o", "--output", required=True, help="the MP4 to write")
    p.add_argument("--html", help="also write a self-contained HTML page playing it")
    p.add_argument("--filmstrip", help="also write a PNG filmstrip (one frame a second)")
    p.add_argument("--config", nargs="+", default=[project_file(DEFAULT_CONFIG)],
                   help="the run's config files, merged in order (default: the checkout's "
                        "config/config.yaml, from any directory)")
    p.add_argument("--configuration", default="",
                   help="configuration name for the title (default: from the file)")
    a = p.parse_args(argv)
    try:
        check_gl()
        s = settings_mod.load(*a.config)
        if a.backward:
            rec = load_recording(a.trials, a.case, stage=-1, refinement=-1)
        else:
            if a.refinement is None:
                p.error("--refinement is needed for an attempt file (or --backward)")
            rec = load_recording(a.trials, a.case, a.stage, a.refinement)
        conf = a.configuration or io.read_meta(a.trials).get("configuration", "")
        c = clip(s, rec, conf)
        n = render_clip(s, c, a.output, a.html, a.filmstrip)
    except (RenderUnavailable, ReplayError, FileNotFoundError, ValueError) as e:
        print(error_line(e), file=sys.stderr)
        return 1
    print(f"{a.output}: {n} frames, {c.title}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
