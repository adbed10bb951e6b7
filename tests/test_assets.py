"""The committed ``assets/<case>.xml`` are the builder's output, and each opens on its own."""

from __future__ import annotations

import mujoco
import pytest

from g2p import settings
from g2p.body.quadruped import case_mjcf
from g2p.cli import main as g2p_main

CASES = ("air", "floor", "light", "heavy", "weak", "cut")


@pytest.fixture(scope="module")
def s(config_path):
    return settings.load(config_path)


@pytest.fixture(scope="module")
def assets(config_path):
    return config_path.parents[1] / "assets"


def test_every_case_of_the_config_has_its_asset(s, assets):
    assert sorted(s.cases) == sorted(CASES)
    assert sorted(p.stem for p in assets.glob("*.xml")) == sorted(CASES)


@pytest.mark.parametrize("case", CASES)
def test_asset_is_the_builders_output(s, assets, case):
    committed = (assets / f"{case}.xml").read_text(encoding="utf-8")
    assert committed == case_mjcf(s.body, s.case(case)), (
        f"assets/{case}.xml differs from the builder: regenerate with `g2p body --assets assets`")


@pytest.mark.parametrize("case", ("air", "heavy"))
def test_asset_compiles_from_its_file(assets, case):
    model = mujoco.MjModel.from_xml_path(str(assets / f"{case}.xml"))
    assert (model.nu, model.ntendon) == (12, 12)


def test_g2p_body_prints_the_case(s, capsys, config_path):
    assert g2p_main(["body", "--case", "floor", "--config", str(config_path)]) == 0
    assert capsys.readouterr().out == case_mjcf(s.body, s.case("floor"))


def test_g2p_body_unknown_case_names_it(capsys, config_path):
    assert g2p_main(["body", "--case", "nope", "--config", str(config_path)]) == 2
    assert "'nope'" in capsys.readouterr().err
