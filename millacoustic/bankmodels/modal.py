"""The modal model fitted by fit-tf: the shell's response at any exact angle.

``h(phi, t) = sum_i g_i(t) cos(n_i phi)`` (``sin`` for the terms of kind 1), one
impulse response ``g_i`` per circumferential order ``n_i``, from ``/model`` of bank.h5
(docs/schema.md; how it is identified: :mod:`millacoustic.tf.modal_fit`). At the bank's
angles it returns the measured responses; between them each order keeps its own shape.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError, SchemaError
from ..tf.modal_fit import shapes
from .base import BankModel


class ModalModel(BankModel):
    """Responses from the circumferential-order impulse responses of ``/model``.

    Parameters
    ----------
    order : ndarray of int, (n_terms,)
    kind : ndarray of int, (n_terms,)
        0: ``cos n phi``, 1: ``sin n phi``.
    order_ir : ndarray, (n_terms, n_taps)
        Pa per N s.
    sample_rate_hz : float
    band_hz : (2,)
    """

    def __init__(self, order, kind, order_ir, sample_rate_hz: float, band_hz):
        self.order = np.asarray(order, dtype=np.int64)
        self.kind = np.asarray(kind, dtype=np.uint8)
        self.order_ir = np.asarray(order_ir, dtype=np.float64)
        self.sample_rate_hz = float(sample_rate_hz)
        self.n_taps = int(self.order_ir.shape[1])
        self.band_hz = np.asarray(band_hz, dtype=np.float64)

    @classmethod
    def from_bank(cls, bank) -> ModalModel:
        if bank.model is None:
            raise SchemaError(
                f"{bank.path or 'bank'}: holds no modal model (/model); refit it with "
                "`millac fit-tf` (the model needs the hammer positions on a regular grid), "
                "or use --interp linear"
            )
        m = bank.model
        return cls(m.order, m.kind, m.order_ir, bank.sample_rate_hz, bank.band_hz)

    def response(self, phi_deg) -> np.ndarray:
        q = np.atleast_1d(np.asarray(phi_deg, dtype=np.float64))
        if not np.all(np.isfinite(q)):
            raise ParameterError(f"modal model: phi_deg holds NaN or infinite angles: {q}")
        return shapes(self.order, self.kind, q) @ self.order_ir
