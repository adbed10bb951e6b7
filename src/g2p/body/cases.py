"""A config's case as a compiled body, whichever kind of body the config describes.

The quadruped is built from its parametric description (``g2p.body.quadruped``); a user's
muscle-driven model is read from its MJCF file (``g2p.body.mjcf``). Both are plain imports, so
the code hash of every job that loads a body covers both builders: an edit to either reruns
the physics (a few quadruped jobs more than strictly needed, never a stale result).
"""

from __future__ import annotations

from g2p.body import mjcf
from g2p.body.model import Body
from g2p.body.quadruped import build
from g2p.names import QUADRUPED, Layout
from g2p.settings import BodySettings, Settings


def load_case(settings: Settings, case: str) -> Body:
    """The compiled body of the case named ``case`` (unknown names raise, listing the known):
    the quadruped from its parametric description, or the user's MJCF model."""
    if settings.body.mjcf is not None:
        return Body(**mjcf.compile_case(settings.body.mjcf, settings.case(case)))
    return build(settings.body, settings.case(case))


def body_layout(body: BodySettings) -> Layout:
    """The layout of a body's arrays without building a case: the quadruped's, or the one an
    MJCF body's config names (``g2p.body.mjcf.model_layout``)."""
    if body.mjcf is None:
        return QUADRUPED
    return mjcf.model_layout(body.mjcf)
