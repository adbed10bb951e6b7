"""The Kaplan-Meier estimate of time to an event, with censoring, and its median's interval.

Used for the injury study's recovery: the time is the number of refinements until a run's
error is back within its tolerance, censored at the stage's last refinement when it never is.
Plain numpy over arrays, so the estimator is tested on hand-made times (tests/test_survival.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

#: One half, and the rounding of a Kaplan-Meier product of a few hundred factors: a fraction
#: of seeds is at least 1/n away from 1/2 unless it is 1/2.
HALF = 0.5 + 1e-9


def km_median(times: np.ndarray, recovered: np.ndarray) -> float | None:
    """Kaplan-Meier median time to recovery: the first time by which the estimated fraction
    not yet recovered is at most one half; None when it never is (too many censored).

    ``times`` is the recovery time, or the censoring time where ``recovered`` is false. A
    fraction of exactly one half (7 of 14 seeds) counts as reached, whatever the rounding of
    the product (``HALF``).
    """
    times, recovered = np.asarray(times, float), np.asarray(recovered, bool)
    surv = 1.0
    for t in np.unique(times[recovered]):
        at_risk = np.sum(times >= t)
        events = np.sum((times == t) & recovered)
        surv *= 1.0 - events / at_risk
        if surv <= HALF:
            return float(t)
    return None


@dataclass(frozen=True)
class KaplanMeier:
    """The Kaplan-Meier estimate at each distinct event time: ``at_risk`` (times >= t),
    ``events`` (recovered at t), ``survival`` (the fraction not yet recovered just after t)
    and Greenwood's standard error of it, ``se``."""

    times: np.ndarray
    at_risk: np.ndarray
    events: np.ndarray
    survival: np.ndarray
    se: np.ndarray


def kaplan_meier(times: np.ndarray, recovered: np.ndarray) -> KaplanMeier:
    """The Kaplan-Meier curve of recovery times (censoring times where ``recovered`` is false;
    a seed censored at t is still at risk at t) with Greenwood's variance,
    Var S(t) = S(t)^2 sum_{t_j <= t} d_j / (n_j (n_j - d_j)); where S(t) = 0 the variance is 0.
    """
    times, recovered = np.asarray(times, float), np.asarray(recovered, bool)
    ev = np.unique(times[recovered])
    n = np.array([np.sum(times >= t) for t in ev], dtype=float)
    d = np.array([np.sum((times == t) & recovered) for t in ev], dtype=float)
    surv = np.cumprod(1.0 - d / n) if ev.size else np.zeros(0)
    # where every seed at risk recovers (n = d) S drops to 0 for good, and so does its se
    greenwood = np.cumsum(np.where(n > d, d / (n * np.maximum(n - d, 1.0)), 0.0))
    se = np.where(surv > 0, surv * np.sqrt(greenwood), 0.0)
    return KaplanMeier(ev, n.astype(int), d.astype(int), surv, se)


def median_interval(times: np.ndarray, recovered: np.ndarray, alpha: float = 0.05
                    ) -> tuple[float | None, float | None, float | None]:
    """The Kaplan-Meier median time to recovery and its Brookmeyer-Crowley interval.

    Brookmeyer R, Crowley J (1982), "A confidence interval for the median survival time",
    Biometrics 38(1):29-41: the interval is the set of times t at which the pointwise test
    of S(t) = 1/2 is not rejected at level ``alpha``, here the plain (untransformed) test
    |S(t) - 1/2| <= z_{1 - alpha/2} se(t) with Greenwood's se (``kaplan_meier``). S steps
    only at event times, so the set is a union of steps [t_j, t_{j+1}); reported is its
    closure: the first event time in it and the first event time after its last step (the
    convention of SAS's LIFETEST and statsmodels' ``quantile_ci``). Returns (median, low,
    high); None for a value past the follow-up: a median never reached (S > 1/2 at the last
    time), a set whose last step lasts to the end of follow-up (high), or no step in it
    before the end (low). When S jumps across 1/2 at one event time t with the test
    rejected on both sides (heavy ties, as when most seeds recover at the same refinement)
    the set is empty and the interval is that time, (t, t, t).
    """
    km = kaplan_meier(times, recovered)
    median = km_median(times, recovered)
    z = float(sps.norm.ppf(1.0 - alpha / 2.0))
    inside = np.flatnonzero(np.abs(km.survival - 0.5) <= z * km.se)
    if not inside.size:
        return median, median, median
    low = float(km.times[inside[0]])
    last = inside[-1]
    high = float(km.times[last + 1]) if last + 1 < km.times.size else None
    return median, low, high
