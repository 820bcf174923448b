"""emcee moves used by :func:`ogdenfit.sample` (imports emcee: load only when sampling).

:class:`SnookerMove` is the differential-evolution snooker update of Ter Braak & Vrugt
(2008), *Stat. Comput.* 18:435. For a walker ``x`` and three walkers ``z, z1, z2`` of the
complementary sets, with ``e = (x - z) / |x - z|``,

    ``x' = x + gamma ((z1 - z2) . e) e``,  accepted with probability
    ``min(1, p(x') / p(x) (|x' - z| / |x - z|)**(d - 1))``.

emcee 3.1.6 (the latest release) ships ``emcee.moves.DESnookerMove`` with ``e`` computed as
``(x - z) / sqrt(|x - z|)`` (not a unit vector) and the factor halved; that proposal does not
leave the target invariant: on a posterior that is exactly Student's t its central intervals
come out about 6 % too narrow (fixed upstream after that release, emcee pull request 531).
This class is the corrected update, vectorised over the walkers of a half-step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from emcee.moves.red_blue import RedBlueMove

__all__ = ["SnookerMove"]


class SnookerMove(RedBlueMove):
    """Differential-evolution snooker move (Ter Braak & Vrugt 2008), corrected.

    Parameters
    ----------
    gammas : float
        Step factor along the snooker line (1.7, as recommended by the reference and as
        emcee's ``DESnookerMove``).
    **kwargs
        Passed to emcee's ``RedBlueMove`` (the ensemble is split in 4, as emcee's).
    """

    def __init__(self, gammas: float = 1.7, **kwargs: Any) -> None:
        self.gammas = float(gammas)
        kwargs["nsplits"] = 4
        super().__init__(**kwargs)

    def get_proposal(self, s: Any, c: Any, random: Any) -> tuple[Any, Any]:
        ns, ndim = s.shape
        # one walker of each of the three other sets, in a random order for each walker
        picks = np.stack([c[j][random.randint(len(c[j]), size=ns)] for j in range(3)], axis=1)
        order = np.argsort(random.rand(ns, 3), axis=1)
        picks = np.take_along_axis(picks, order[:, :, None], axis=1)
        z, z1, z2 = picks[:, 0], picks[:, 1], picks[:, 2]
        delta = s - z
        with np.errstate(divide="ignore", invalid="ignore"):
            norm = np.linalg.norm(delta, axis=1)
            e = delta / norm[:, None]
            step = self.gammas * np.sum(e * (z1 - z2), axis=1)
            q = s + step[:, None] * e
            factors = (ndim - 1.0) * (np.log(np.linalg.norm(q - z, axis=1)) - np.log(norm))
        bad = ~np.isfinite(factors)  # x == z: no line; a rejected proposal
        if bad.any():
            q[bad] = s[bad]
            factors[bad] = -np.inf
        return q, factors
