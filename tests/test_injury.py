"""Injury: a weakened and a cut muscle in the parametric body, and its config."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from g2p import settings as settings_mod
from g2p.body.cases import load_case
from g2p.body.model import Body
from g2p.config import ConfigError
from g2p.learning.babble import babble_activations, n_steps
from g2p.names import LEGS, MUSCLES_PER_LEG, QUADRUPED
from g2p.settings import validate

# the quadruped's layout, as the tests name it
ACT_COLS = QUADRUPED.act_cols
N_MUSCLES = QUADRUPED.n_muscles

INJURED = ACT_COLS.index("act_rb_1")  # the weak and cut cases' muscle


def _forces(b: Body, qlegs: np.ndarray, act: np.ndarray) -> mujoco.MjData:
    """Forward dynamics at a posture of the legs with the muscles' activation states set."""
    d = mujoco.MjData(b.model)
    d.qpos[b.qpos_legs] = qlegs
    d.act[:] = act
    d.ctrl[:] = act
    mujoco.mj_forward(b.model, d)
    return d


POSTURES = [np.tile([-0.55, 0.225], 4), np.tile([0.5, -0.8], 4), np.tile([-0.9, 0.7], 4)]


def test_default_config_has_weak_and_cut(settings):
    weak, cut = settings.case("weak"), settings.case("cut")
    assert (weak.injury.leg, weak.injury.muscle, weak.injury.fraction) == ("rb", 1, 0.3)
    assert (cut.injury.leg, cut.injury.muscle, cut.injury.fraction) == ("rb", 1, 0.0)
    assert cut.injury.cut and not weak.injury.cut
    assert settings.case("floor").injury is None
    floor = settings.case("floor")
    assert (weak.fixed, weak.floor, weak.load_density) == (floor.fixed, floor.floor, None)


@pytest.mark.parametrize("case", ["weak", "cut"])
def test_full_activation_force_is_fraction_of_healthy(bodies, settings, case):
    fraction = settings.case(case).injury.fraction
    for q in POSTURES:
        healthy = _forces(bodies["floor"], q, np.ones(N_MUSCLES)).actuator_force
        injured = _forces(bodies[case], q, np.ones(N_MUSCLES)).actuator_force
        assert abs(healthy[INJURED]) > 1.0  # the healthy muscle does pull
        assert injured[INJURED] == pytest.approx(fraction * healthy[INJURED], rel=1e-9,
                                                 abs=1e-12)
        others = np.arange(N_MUSCLES) != INJURED
        np.testing.assert_allclose(injured[others], healthy[others], rtol=1e-12)


def test_only_the_named_muscle_is_injured(fresh_cfg, bodies):
    # every other (leg, muscle) keeps its force: the injury is addressed by name, not index
    for leg in LEGS:
        for k in range(MUSCLES_PER_LEG):
            fresh_cfg["cases"]["x"] = {"fixed": True, "floor": False, "load_density": None,
                                       "injury": {"leg": leg, "muscle": k, "fraction": 0.5}}
            s = settings_mod.from_config(validate(fresh_cfg))
            m = load_case(s, "x").model
            gain = m.actuator_gainprm[:, 2]
            i = ACT_COLS.index(f"act_{leg}_{k}")
            assert m.actuator(i).name == f"{leg}_muscle{k}"
            assert gain[i] == pytest.approx(0.5 * bodies["air"].model.actuator_gainprm[i, 2])
            assert (np.delete(gain, i) == np.delete(bodies["air"].model.actuator_gainprm[:, 2],
                                                    i)).all()


def test_cut_tendon_carries_nothing(bodies):
    cut, floor = bodies["cut"], bodies["floor"]
    tendon = cut.model.actuator_trnid[INJURED, 0]
    assert cut.model.tendon(tendon).name == "rb_tendon1"
    assert cut.model.tendon_stiffness[tendon] == 0.0 and cut.model.tendon_damping[tendon] == 0.0
    on, off = np.ones(N_MUSCLES), np.ones(N_MUSCLES)
    off[INJURED] = 0.0
    for q in POSTURES:
        d_on, d_off = _forces(cut, q, on), _forces(cut, q, off)
        assert d_on.actuator_force[INJURED] == 0.0
        # its activation moves nothing: the same generalized forces with it on or off
        np.testing.assert_array_equal(d_on.qfrc_actuator, d_off.qfrc_actuator)
        # and what the cut removed from the healthy body's springs is that tendon's own pull:
        # along the direction the healthy muscle acts on the joints, and not zero
        h = _forces(floor, q, np.zeros(N_MUSCLES))
        h1 = np.zeros(N_MUSCLES)
        h1[INJURED] = 1.0
        direction = _forces(floor, q, h1).qfrc_actuator - h.qfrc_actuator
        removed = h.qfrc_spring - _forces(cut, q, np.zeros(N_MUSCLES)).qfrc_spring
        assert np.linalg.norm(direction) > 0
        cos = removed @ direction / (np.linalg.norm(removed) * np.linalg.norm(direction) + 1e-300)
        if np.linalg.norm(removed) > 1e-9:
            assert abs(cos) == pytest.approx(1.0, abs=1e-9)
    # at a stretched posture the healthy tendon's spring does pull (so the check above bites)
    q = POSTURES[1]
    assert np.abs(_forces(floor, q, np.zeros(N_MUSCLES)).qfrc_spring
                  - _forces(cut, q, np.zeros(N_MUSCLES)).qfrc_spring).max() > 1e-3


@pytest.mark.parametrize("case", ["weak", "cut"])
def test_injured_body_babbles_without_warnings(bodies, case):
    b = bodies[case]
    d = mujoco.MjData(b.model)
    act = babble_activations(n_steps(2.0, b.dt), N_MUSCLES, b.dt, 3.0, np.random.default_rng(2))
    for row in act:
        d.ctrl[:] = row
        mujoco.mj_step(b.model, d)
    assert [int(w.number) for w in d.warning] == [0] * len(d.warning)
    assert np.isfinite(d.qpos).all()


def _raises(cfg: dict, *needles: str) -> None:
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    for n in needles:
        assert n in str(err.value), f"{n!r} not in {str(err.value)!r}"


@pytest.mark.parametrize("key, value, needles", [
    ("leg", "rx", ("cases.weak.injury.leg", "'rx'", "rb")),
    ("muscle", 3, ("cases.weak.injury.muscle", "3", "<= 2")),
    ("muscle", -1, ("cases.weak.injury.muscle", ">= 0")),
    ("muscle", 1.5, ("cases.weak.injury.muscle", "integer")),
    ("fraction", 1.2, ("cases.weak.injury.fraction", "1.2", "<= 1")),
    ("fraction", -0.1, ("cases.weak.injury.fraction", ">= 0")),
    ("fraction", float("nan"), ("cases.weak.injury.fraction", "NaN")),
])
def test_bad_injury_is_a_config_error_naming_the_key(fresh_cfg, key, value, needles):
    fresh_cfg["cases"]["weak"]["injury"][key] = value
    _raises(fresh_cfg, *needles)


def test_injury_keys_are_checked(fresh_cfg):
    fresh_cfg["cases"]["weak"]["injury"]["tendon"] = 1
    _raises(fresh_cfg, "cases.weak.injury", "tendon")
    del fresh_cfg["cases"]["weak"]["injury"]["tendon"]
    del fresh_cfg["cases"]["weak"]["injury"]["fraction"]
    _raises(fresh_cfg, "cases.weak.injury", "fraction")


def test_schema_legs_and_muscles_match_the_layout():
    from g2p.config import load_schema

    inj = load_schema()["properties"]["cases"]["patternProperties"]["^[A-Za-z0-9_]+$"][
        "properties"]["injury"]["properties"]
    assert tuple(inj["leg"]["enum"]) == LEGS
    assert (inj["muscle"]["minimum"], inj["muscle"]["maximum"]) == (0, MUSCLES_PER_LEG - 1)


def test_audit_reports_the_injured_legs_own_coverage(settings, bodies):
    import dataclasses

    from g2p.analysis.audit import AUDIT_SCHEMA, audit_case, leg_coverage

    small = dataclasses.replace(settings.audit, n_postures=12, hold_s=0.2)
    babble = dataclasses.replace(settings.babble, duration_s=1.0)
    box = ([settings.task.cyclical.thigh_range, settings.task.cyclical.shin_range] * 4, QUADRUPED)
    rows = {}
    for case in ("floor", "cut"):
        row, q_hold, q_babble = audit_case(bodies[case], small, babble, settings.task.cyclical,
                                           settings.body.torso.half_size[2], 0,
                                           settings.case(case).injury)
        rows[case] = row
        per_leg = leg_coverage(q_hold, *box, small.grid)
        assert row.static_coverage == pytest.approx(per_leg.mean())
    cut = rows["cut"]
    assert cut.injured_leg == "rb"
    assert cut.injured_leg_static_coverage == pytest.approx(per_leg[LEGS.index("rb")])
    assert cut.injured_leg_babble_coverage == pytest.approx(
        leg_coverage(q_babble, *box, small.grid)[0])
    assert rows["floor"].injured_leg is None and rows["floor"].injured_leg_static_coverage is None
    import polars as pl

    table = pl.concat([pl.DataFrame([r.as_dict()], schema=AUDIT_SCHEMA) for r in rows.values()])
    assert table.columns == list(AUDIT_SCHEMA) and table["injured_leg"].to_list() == [None, "rb"]
