"""The response of the nearest bank angle (periodic; a tie goes to the lower angle)."""

from __future__ import annotations

import numpy as np

from .linear import LinearModel


class NearestModel(LinearModel):
    """Each angle takes the measured response of the nearest bank angle."""

    def response(self, phi_deg) -> np.ndarray:
        q = np.mod(np.atleast_1d(np.asarray(phi_deg, dtype=np.float64)), 360.0)
        d = np.abs(q[:, None] - self.phi_deg[None, :])
        d = np.minimum(d, 360.0 - d)
        return self.ir[np.argmin(d, axis=1)]
