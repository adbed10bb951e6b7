"""Videos: the render model leaves the dynamics alone, a replay puts the body where the
simulation had it, and a rendered clip is a real video of the body.

Rendering needs OpenGL (``MUJOCO_GL=egl`` with Mesa, no GPU). Where no context can be made
the rendering tests skip, except in CI (``CI`` set), where they fail: a CI machine must render.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import mujoco
import numpy as np
import polars as pl
import pytest

from g2p import io, video
from g2p.body.quadruped import case_mjcf
from g2p.body.sim import run_open_loop
from g2p.body.trial import trial_frame
from g2p.config import rng
from g2p.learning.babble import babble_activations
from g2p.names import LEGS, QUADRUPED
from g2p.video import media, render

# the quadruped's layout, as the tests name it
N_MUSCLES = QUADRUPED.n_muscles
Q_COLS = QUADRUPED.q_cols

FPS = 30


@pytest.fixture(scope="module")
def gl():
    """An OpenGL context can be made (skip without one; fail in CI)."""
    try:
        render.check_gl()
    except render.RenderUnavailable as e:
        if os.environ.get("CI"):
            pytest.fail(f"CI must render: {e}")
        pytest.skip(str(e))


def _acts(body, n: int, seed: int = 0) -> np.ndarray:
    return babble_activations(n, N_MUSCLES, body.dt, 3.0, rng(seed, "video-test", body.case),
                              0.0, 1.0)


def _trial_file(tmp_path: Path, body, n: int, case: str, with_qpos: bool = True,
                meta: dict | None = None) -> Path:
    """A backward-style trials file of ``n`` steps of babbling on ``body`` (float32 record)."""
    trial = run_open_loop(body, _acts(body, n))
    df = trial_frame(trial, stage=-1, case=case, refinement=-1).with_columns(
        **{f"qdes_{c[2:]}": pl.lit(0.0, dtype=pl.Float32) for c in Q_COLS})
    if not with_qpos:
        df = df.drop([c for c in df.columns if c.startswith("qpos_")])
    path = tmp_path / f"{case}_trials.parquet"
    io.write_parquet(df, path, {"configuration": "fb1-tac1-multi",
                                "qpos_joints": {case: list(trial.qpos_joints)}, **(meta or {})})
    return path


# --- no rendering needed ------------------------------------------------------------------------

def test_render_model_steps_bit_identically(settings, case_body):
    """Camera, light, checker floor (a visual plane in air), visual options: same dynamics."""
    case, body = case_body
    rm = render.render_model(settings, case)
    assert rm.ngeom >= body.model.ngeom and rm.ncam == body.model.ncam + 1
    assert (rm.nq, rm.nv, rm.nu, rm.nsensordata) == (body.model.nq, body.model.nv,
                                                       body.model.nu, body.model.nsensordata)
    acts = _acts(body, 800)
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out = []
    for m in (body.model, rm):
        d = mujoco.MjData(m)
        states = np.empty((len(acts), mujoco.mj_stateSize(m, spec)))
        sens = np.empty((len(acts), m.nsensordata))
        for t, a in enumerate(acts):
            d.ctrl[:] = a
            mujoco.mj_step(m, d)
            mujoco.mj_getState(m, d, states[t], spec)
            sens[t] = d.sensordata
        out.append((states, sens, d.qacc.copy(), d.qfrc_constraint.copy()))
    (sa, ya, aa, fa), (sb, yb, ab, fb) = out
    assert np.abs(sa[-1] - sa[0]).max() > 1e-3  # the body moved
    assert np.array_equal(sa, sb) and np.array_equal(ya, yb)
    assert np.array_equal(aa, ab) and np.array_equal(fa, fb)


def test_render_mjcf_only_adds(settings):
    """The render model's MJCF is the simulated one plus render-only elements."""
    base = case_mjcf(settings.body, settings.case("floor"))
    xml = render.render_mjcf(base, settings.render)
    assert 'name="render_track"' in xml and 'mode="track"' in xml
    assert 'name="render_follow"' in xml and 'builtin="checker"' in xml
    assert 'material="render_floor"' in xml


@pytest.mark.parametrize("case", ["floor", "heavy", "air"])
def test_replayed_feet_are_where_the_simulation_had_them(settings, bodies, tmp_path, case):
    """Feet of the stored (float32) record replayed = the simulation's, within its rounding."""
    body = bodies[case]
    n = 600
    acts = _acts(body, n)
    m = body.model
    d = mujoco.MjData(m)
    ids = [m.site(f"{leg}_foot").id for leg in LEGS]
    feet_sim = np.empty((n, len(LEGS), 3))
    for t in range(n):  # mj_step's positions stage sees the state before the step
        d.ctrl[:] = acts[t]
        mujoco.mj_step(m, d)
        feet_sim[t] = d.site_xpos[ids]
    trial = run_open_loop(body, acts)
    rm = render.render_model(settings, case)
    # exact positions replay exactly: the render model's kinematics are the simulation's
    assert np.array_equal(render.foot_positions(rm, trial.qpos), feet_sim)
    path = _trial_file(tmp_path, body, n, case)
    rec = render.load_recording(path, case, stage=-1, refinement=-1)
    assert rec.qpos.shape == (n, m.nq)
    if body.on_floor:
        assert np.abs(rec.qpos[:, 0]).max() > 1e-4  # the root moved: it is in the record
    feet = render.foot_positions(rm, rec.qpos)
    # float32 rounding of each coordinate, times a lever of at most 2 m (body length plus legs)
    rounding = np.abs(trial.qpos - rec.qpos).sum(axis=1)
    assert rounding.max() > 0
    err = np.linalg.norm(feet - feet_sim, axis=2).max(axis=1)
    assert np.all(err <= 2.0 * rounding + 1e-12)


def test_file_without_replay_columns_names_it(bodies, tmp_path):
    path = _trial_file(tmp_path, bodies["floor"], 50, "floor", with_qpos=False)
    with pytest.raises(render.ReplayError, match=str(path)):
        render.load_recording(path, "floor", stage=-1, refinement=-1)
    assert video.main([str(path), "--case", "floor", "--backward", "-o",
                       str(tmp_path / "x.mp4")]) == 1


def test_missing_trial_lists_what_the_file_holds(bodies, tmp_path):
    path = _trial_file(tmp_path, bodies["floor"], 50, "floor")
    with pytest.raises(render.ReplayError, match="holds"):
        render.load_recording(path, "heavy", stage=-1, refinement=-1)


def test_frame_rows_are_the_nearest_recorded_states():
    time = np.arange(4000) * 0.0025  # a 10 s trial
    rows = render.frame_rows(time, FPS)
    assert len(rows) == 300
    brute = np.abs(time[None, :] - (np.arange(300) / FPS)[:, None]).argmin(axis=1)
    assert np.array_equal(rows, brute)
    assert len(render.frame_rows(np.arange(400) * 0.0025, FPS)) == 30  # 1 s


def test_pair_frames_stream_and_hold_the_shorter_side():
    """A pair is composed one frame at a time from two streams (a pair job never holds a
    trial); the shorter side holds its last picture, and an empty side is an error."""
    strip = media.Strip(np.zeros((4, 3, 3), np.uint8), 0.0, 2.0, 0.0, 1.0, 0, 4)

    def side(n, value):
        yield from (np.full((2, 3, 3), value + i, np.uint8) for i in range(n))

    frames = list(media.pair_frames(side(3, 10), side(5, 100), (strip, strip), fps=2.0))
    assert len(frames) == 5
    assert [f[0, 0, 0] for f in frames] == [10, 11, 12, 12, 12]  # left holds its last
    assert [f[0, 3, 0] for f in frames] == [100, 101, 102, 103, 104]
    assert frames[0].shape == (2 + 4, 6, 3)
    with pytest.raises(ValueError, match="no frames"):
        list(media.pair_frames(side(0, 0), side(2, 0), (strip, strip), fps=2.0))


def test_filmstrip_keeps_every_step_th_frame_while_passing_all():
    kept: list = []
    frames = [np.full((1, 1, 3), i, np.uint8) for i in range(7)]
    passed = list(media.keep_filmstrip(iter(frames), 3, kept))
    assert [int(f[0, 0, 0]) for f in passed] == list(range(7))
    assert [i for i, _ in kept] == [0, 3, 6]
    assert all(int(f[0, 0, 0]) == i for i, f in kept)


def test_report_labels_name_configuration_case_and_error(tmp_path):
    info = {"configuration": "fb1-tac1-multi", "case": "floor", "trial": "backward test",
            "stage": -1, "refinement": -1, "rmse_deg": 1.664}
    p = tmp_path / "a.json"
    p.write_text(json.dumps(info))
    assert video.report_labels(p) == {"configuration": "fb1-tac1-multi", "case": "floor",
                                      "trial": "backward test", "RMSE (deg)": "1.66",
                                      "video": "yes"}
    # the filmstrip: the same labels but the last (the report's switch, not its first column)
    strip = video.report_labels(p, video=False)
    assert list(strip) == list(video.report_labels(p)) and list(strip)[-1] == "video"
    assert {k: v for k, v in strip.items() if k != "video"} == {
        k: v for k, v in video.report_labels(p).items() if k != "video"}
    assert strip["video"] == "no"
    q = tmp_path / "b.json"
    q.write_text(json.dumps({"left": info, "right": {**info, "configuration": "fb0-tac0-single",
                                                     "rmse_deg": 1.8}, "what": "x"}))
    lab = video.report_labels(q)
    assert lab["configuration"] == "fb1-tac1-multi | fb0-tac0-single"
    assert lab["case"] == "floor" and lab["RMSE (deg)"] == "1.66 | 1.80"


# --- rendering ------------------------------------------------------------------------------------

def _warm(frame: np.ndarray) -> np.ndarray:
    """Pixels of the body's colours (orange torso and legs, pink shins): red well above blue;
    floor and sky are grey and blue."""
    f = frame.astype(int)
    return (f[..., 0] - f[..., 2]) > 60


def test_one_second_clip(settings, bodies, tmp_path, gl):
    path = _trial_file(tmp_path, bodies["floor"], 400, "floor")  # 1 s
    rec = render.load_recording(path, "floor", stage=-1, refinement=-1)
    c = video.clip(settings, rec, "fb1-tac1-multi")
    mp4, page, png = tmp_path / "c.mp4", tmp_path / "c.html", tmp_path / "c.png"
    assert video.render_clip(settings, c, mp4, page, png) == 30
    frames, fps = media.read_mp4(mp4)
    r = settings.render
    assert frames.shape == (30, r.height, r.width, 3) and fps == FPS
    assert all(f.std() > 20 for f in frames)  # not blank
    diffs = [np.abs(frames[i + 1].astype(int) - frames[i]).mean() for i in range(29)]
    assert min(diffs) > 0.05  # every frame differs from the one before: the body moves
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 1.0
    assert all(_warm(f).mean() > 0.01 for f in frames)  # the body is in every picture
    text = page.read_text()
    assert "fb1-tac1-multi" in text and "floor" in text and "RMSE" in text
    import base64
    data = text.split("data:video/mp4;base64,")[1].split('"')[0]
    assert base64.b64decode(data) == mp4.read_bytes()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_body_check_can_fail(settings, gl):
    """The body-pixel check fails on a picture without the body: a camera looking away."""
    import dataclasses

    r = settings.render
    away = dataclasses.replace(r, camera=dataclasses.replace(r.camera, lookat=(0.0, 30.0, 0.0)))
    base = case_mjcf(settings.body, settings.case("floor"))
    pictures = []
    for rs in (away, r):
        rm = mujoco.MjModel.from_xml_string(render.render_mjcf(base, rs))
        d = mujoco.MjData(rm)
        with render.Renderer(rm, rs) as ren:
            render.pose(rm, d, rm.qpos0.copy())
            pictures.append(ren.render(d))
    empty, standing = pictures
    assert empty.std() > 5  # floor and sky are drawn
    assert _warm(empty).mean() < 0.001 < 0.01 < _warm(standing).mean()


def test_pair_with_plots_and_cursor(settings, bodies, tmp_path, gl):
    path = _trial_file(tmp_path, bodies["floor"], 200, "floor")  # 0.5 s
    rec = render.load_recording(path, "floor", stage=-1, refinement=-1)
    a = video.clip(settings, rec, "fb1-tac1-multi")
    b = video.clip(settings, rec, "fb0-tac0-single")
    for name, c in (("a", a), ("b", b)):
        video.render_clip(settings, c, tmp_path / f"{name}.mp4", None, None)
    out = tmp_path / "pair.mp4"
    n = video.render_pair(settings, a, b, tmp_path / "a.mp4", tmp_path / "b.mp4", out,
                          tmp_path / "pair.html", tmp_path / "pair.png", "test pair")
    frames, _ = media.read_mp4(out)
    r = settings.render
    assert n == 15 and frames.shape == (15, r.height + r.plot_height, 2 * r.width, 3)
    plots = frames[:, r.height:].astype(int)
    red = (plots[..., 0] > 150) & (plots[..., 1] < 90) & (plots[..., 2] < 90)
    cursor_first = np.flatnonzero(red[0, :, : r.width].any(axis=0))
    cursor_last = np.flatnonzero(red[-1, :, : r.width].any(axis=0))
    assert len(cursor_first) and len(cursor_last)
    assert cursor_last.mean() > cursor_first.mean() + 100  # the cursor moved with time


def test_video_job_labels_carry_provenance(cfg, bodies, tmp_path, gl):
    """A video's .json names the job's code hash and the replayed run's seed and hashes, as a
    dataset's metadata does."""
    from g2p.pipeline.video_jobs import video_job

    run = {"seed": 7, "config_hash": "run-config", "code_hash": "run-code"}
    path = _trial_file(tmp_path, bodies["air"], 200, "air", meta=run)
    out = {k: tmp_path / f"v.{k}" for k in ("mp4", "html", "png", "json")}
    video_job(cfg, "E2H", "fb1-tac1-multi", "air", None, path, out["mp4"], out["html"],
              out["png"], out["json"], code="video-code")
    info = json.loads(out["json"].read_text())
    assert info["case"] == "air" and info["configuration"] == "fb1-tac1-multi"
    prov = info["provenance"]
    assert prov["code_hash"] == "video-code" and prov["seed"] == 7
    assert prov["run_config_hash"] == "run-config" and prov["run_code_hash"] == "run-code"
    assert {"config_hash", "packages", "git_commit"} <= set(prov)
    assert prov["packages"]["mujoco"] == mujoco.__version__


def test_command_line(settings, bodies, tmp_path, gl, capsys, config_path):
    path = _trial_file(tmp_path, bodies["heavy"], 200, "heavy")
    out = tmp_path / "cli.mp4"
    assert video.main([str(path), "--case", "heavy", "--backward", "-o", str(out), "--html",
                       str(tmp_path / "cli.html"), "--filmstrip", str(tmp_path / "cli.png"),
                       "--config", str(config_path)]) == 0
    frames, _ = media.read_mp4(out)
    assert len(frames) == 15 and (tmp_path / "cli.html").is_file()
    assert "fb1-tac1-multi, heavy, backward test" in capsys.readouterr().out


def test_missing_gl_names_packages_and_backends(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "nonesuch")
    with pytest.raises(render.RenderUnavailable) as e:
        render.check_gl()
    msg = str(e.value)
    for needle in ("MUJOCO_GL=egl", "MUJOCO_GL=osmesa", "libegl1", "libosmesa6", "nonesuch"):
        assert needle in msg


def test_encoder_preset_reaches_x264(tmp_path):
    """``render.preset`` is what the encoder uses: the slowest and fastest presets give other
    files from the same frames, and both decode to those frames' count and size."""
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(10)]
    sizes = {}
    for preset in ("ultrafast", "veryslow"):
        out = tmp_path / f"{preset}.mp4"
        assert media.write_mp4(out, frames, 30, 23, preset) == 10
        got, fps = media.read_mp4(out)
        assert got.shape == (10, 48, 64, 3) and fps == FPS
        sizes[preset] = out.stat().st_size
    assert sizes["ultrafast"] != sizes["veryslow"]
