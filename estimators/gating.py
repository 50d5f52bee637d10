"""Innovation gating: a chi-square test of the normalised innovation squared (NIS).

A measurement whose NIS exceeds the chi-square quantile of ``probability`` for its
dimension is rejected as an outlier. A filter that has become overconfident (after a long
outage of an accurate sensor, or from an initial error outside its linear range) would then
reject every good measurement too; so after ``max_rejections`` consecutive rejections of one
sensor the next measurement of that sensor is accepted and the count restarts.

References
----------
Bar-Shalom, Y., Li, X. R. & Kirubarajan, T., *Estimation with Applications to Tracking and
Navigation*, Wiley, 2001, §5.4.2 (NIS test) and §11.6 (validation gates).
"""

from __future__ import annotations

from scipy.stats import chi2

__all__ = ["InnovationGate"]


class InnovationGate:
    """Chi-square NIS gate with recovery after repeated rejections.

    Parameters
    ----------
    probability : float or None
        Probability of the gate (``None``: accept everything).
    max_rejections : int
        Consecutive rejections of one sensor after which its next measurement is accepted.

    Attributes
    ----------
    rejected, forced : dict[str, int]
        Per sensor: measurements rejected, and accepted only by the recovery rule.
    """

    def __init__(self, probability: float | None = 0.9999, max_rejections: int = 5):
        if probability is not None and not 0.0 < probability < 1.0:
            raise ValueError(f"gate probability={probability!r} must be in (0, 1) or None")
        if max_rejections < 0:
            raise ValueError(f"max_rejections={max_rejections!r} must be >= 0")
        self.probability = probability
        self.max_rejections = int(max_rejections)
        self._thresholds: dict[int, float] = {}
        self._streak: dict[str, int] = {}
        self.rejected: dict[str, int] = {}
        self.forced: dict[str, int] = {}

    def threshold(self, dof: int) -> float:
        """The NIS threshold for ``dof`` degrees of freedom."""
        if self.probability is None:
            return float("inf")
        if dof not in self._thresholds:
            self._thresholds[dof] = float(chi2.ppf(self.probability, dof))
        return self._thresholds[dof]

    def accept(self, sensor: str, nis: float, dof: int) -> bool:
        """Whether to apply a measurement of ``sensor`` with this NIS and dimension."""
        if nis <= self.threshold(dof):
            self._streak[sensor] = 0
            return True
        streak = self._streak.get(sensor, 0) + 1
        if streak > self.max_rejections:
            self._streak[sensor] = 0
            self.forced[sensor] = self.forced.get(sensor, 0) + 1
            return True
        self._streak[sensor] = streak
        self.rejected[sensor] = self.rejected.get(sensor, 0) + 1
        return False
