"""The body's layout: the quadruped's orders and columns, and a layout read from an MJCF body."""

from __future__ import annotations

import numpy as np
import pytest

from g2p.analysis.audit import leg_coverage
from g2p.analysis.stats import COMPARISONS, body_comparisons
from g2p.names import QUADRUPED, Layout, Limb
from g2p.settings import JointBox

FINGER = Layout((Limb("finger", ("a", "b", "c"), ("m0", "m1", "m2", "m3")),))


def test_the_quadrupeds_columns_keep_their_names_and_order():
    q = QUADRUPED
    assert (q.n_limbs, q.n_joints, q.n_muscles, q.n_inputs) == (4, 8, 12, 28)
    assert q.q_cols[:3] == ("q_rb_thigh", "q_rb_shin", "q_rf_thigh")
    assert q.act_cols[:4] == ("act_rb_0", "act_rb_1", "act_rb_2", "act_rf_0")
    assert q.touch_cols == ("touch_rb", "touch_rf", "touch_lb", "touch_lf")
    assert q.input_cols[24:] == q.touch_cols and q.input_cols[8] == "dq_rb_thigh"
    assert q.limb_kinematic_inputs(1) == [2, 3, 10, 11, 18, 19]
    assert q.limb_touch_input(3) == 27 and q.limb_muscles(2) == [6, 7, 8]
    assert Layout.from_dict(q.to_dict()) == q


def test_a_layout_without_touch_has_no_touch_inputs():
    assert FINGER.touch_cols == () and FINGER.n_inputs == 9 and not FINGER.has_touch
    with pytest.raises(ValueError, match="no touch"):
        FINGER.limb_touch_input(0)


@pytest.mark.parametrize("limbs, match", [
    ((), "at least one limb"),
    ((Limb("x", ("a",), ("m",), "s"), Limb("y", ("b",), ("n",))), "every limb has a touch"),
    ((Limb("x", ("a",), ("m",)), Limb("y", ("b",), ("m",))), "appears twice"),
    ((Limb("x", (), ("m",)),), "at least one of its joints"),
])
def test_a_bad_layout_is_refused(limbs, match):
    with pytest.raises(ValueError, match=match):
        Layout(limbs)


def test_coverage_of_a_three_joint_limb_averages_its_three_pairs():
    boxes = [(0.0, 1.0)] * 3
    # every posture on the diagonal of (a, b); c fixed in one cell
    x = (np.arange(4) + 0.5) / 4
    q = np.column_stack([x, x, np.full(4, 0.1)])
    # (a, b): 4 of 16 cells; (a, c): 4; (b, c): 4
    assert leg_coverage(q, boxes, FINGER, 4)[0] == pytest.approx(4 / 16)
    one = Layout((Limb("arm", ("a",), ("m",)),))
    assert leg_coverage(q[:, :1], boxes[:1], one, 4)[0] == pytest.approx(1.0)


def test_the_quadruped_keeps_every_comparison():
    assert body_comparisons(4, True) == (COMPARISONS, {})


def test_a_one_limb_body_without_touch_tests_feedback_and_best_vs_worst_only():
    comps, untested = body_comparisons(1, False)
    assert [c.name for c in comps] == ["feedback", "best_vs_worst"]
    assert set(untested) == {"ann", "tactile", "hybrid_vs_multi"}
    best = comps[1].level_a.filters
    assert best == {"feedback": True, "tactile": False, "ann": "single"}
    assert "one limb" in untested["ann"] and "touch" in untested["tactile"]


def test_mjcf_task_boxes_drive_each_joint(settings):
    """An MJCF body's cyclical task: each joint over its own box with its own phase lag."""
    import dataclasses

    from g2p.learning.tasks import cyclical, p2p

    lay = FINGER
    joints = {"a": JointBox((0.0, 1.0)), "b": JointBox((-0.5, 0.5), np.pi / 2),
              "c": JointBox((0.2, 0.4))}
    task = dataclasses.replace(settings.task.cyclical, joints=joints, duration_s=1.0)
    d = cyclical(task, 0.002, lay)
    assert d.q.shape == (500, 3)
    for j, box in enumerate(joints.values()):
        assert d.q[:, j].min() >= box.range[0] - 1e-12 and d.q[:, j].max() <= box.range[1] + 1e-12
    assert d.q[0, 0] == pytest.approx(0.5) and d.q[0, 1] == pytest.approx(-0.5)
    pt = dataclasses.replace(settings.task.p2p, joints=joints, duration_s=1.0, smoothing_s=0.0)
    q = p2p(pt, 0.002, np.random.default_rng(0), lay).q
    assert q.shape == (500, 3) and len(np.unique(q[:, 2])) == pt.n_targets
    assert not np.array_equal(q[:, 0], q[:, 2])  # each joint its own targets
