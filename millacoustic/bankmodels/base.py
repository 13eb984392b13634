"""The interface every bank model follows."""

from __future__ import annotations

import abc

import numpy as np


class BankModel(abc.ABC):
    """The response h(phi, t) of the shell at any relative angle.

    Attributes
    ----------
    sample_rate_hz : float
        Sample rate of the responses, Hz.
    n_taps : int
        Length of each response, samples.
    band_hz : ndarray, shape (2,)
        The band in which the response is trustworthy, Hz.
    """

    sample_rate_hz: float
    n_taps: int
    band_hz: np.ndarray

    @classmethod
    @abc.abstractmethod
    def from_bank(cls, bank) -> BankModel:
        """Build the model from a :class:`~millacoustic.schema.BankData`."""

    @abc.abstractmethod
    def response(self, phi_deg) -> np.ndarray:
        """Responses at relative angles ``phi_deg`` (any real values, taken mod 360).

        Parameters
        ----------
        phi_deg : array_like, shape (n_phi,)
            Relative angle of the excitation point to the microphone, degrees.

        Returns
        -------
        ndarray, shape (n_phi, n_taps)
            Pa per N s; tap 0 is the instant of the impulse.
        """
