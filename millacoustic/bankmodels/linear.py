"""The contract's default: linear interpolation in phi between bank angles, periodic."""

from __future__ import annotations

import numpy as np

from ..tf.bank import interpolate_bank
from .base import BankModel


class LinearModel(BankModel):
    """Linear interpolation of the measured responses in phi (a wrapper of
    :func:`~millacoustic.tf.bank.interpolate_bank`)."""

    def __init__(self, ir: np.ndarray, phi_deg: np.ndarray, sample_rate_hz: float, band_hz):
        self.ir = np.asarray(ir, dtype=np.float64)
        self.phi_deg = np.asarray(phi_deg, dtype=np.float64)
        self.sample_rate_hz = float(sample_rate_hz)
        self.n_taps = int(self.ir.shape[1])
        self.band_hz = np.asarray(band_hz, dtype=np.float64)

    @classmethod
    def from_bank(cls, bank) -> LinearModel:
        return cls(bank.ir, bank.phi_deg, bank.sample_rate_hz, bank.band_hz)

    def response(self, phi_deg) -> np.ndarray:
        return interpolate_bank(self.ir, self.phi_deg, phi_deg)
