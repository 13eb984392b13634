"""Bank models: the shell's impulse response at any relative angle phi.

One interface, one module per model (``linear``, ``nearest``, ``modal``: the modal model
fit-tf stores in ``/model``):
a model is built from a :class:`~millacoustic.schema.BankData` and answers
``model.response(phi_deg) -> ndarray (n_phi, n_taps)`` in Pa per N s at the bank's sample
rate, tap 0 being the instant of the impulse (docs/schema.md). Synthesis asks a model for
the responses it needs (at bank angles, at bin centres, or on a fine grid for the
circumferential orders of the load) and never looks inside it.

Usage::

    from millacoustic import bankmodels
    model = bankmodels.get(bank, "linear")
    h = model.response([0.0, 7.5, 352.5])      # (3, n_taps)
"""

from __future__ import annotations

from ..errors import ParameterError
from .base import BankModel
from .linear import LinearModel
from .modal import ModalModel
from .nearest import NearestModel

#: name -> model class; fit-tf's own models register here too
MODELS: dict[str, type[BankModel]] = {
    "linear": LinearModel,
    "nearest": NearestModel,
    "modal": ModalModel,
}


def get(bank, method: str = "linear") -> BankModel:
    """The bank model ``method`` of ``bank`` (a :class:`~millacoustic.schema.BankData`).

    Raises
    ------
    ParameterError
        ``method`` is not one of :data:`MODELS`.
    """
    try:
        cls = MODELS[method]
    except KeyError:
        raise ParameterError(
            f"interpolation method {method!r} is not known; expected one of {sorted(MODELS)}"
        ) from None
    return cls.from_bank(bank)


def best(bank) -> str:
    """The best method a bank offers: ``"modal"`` when it holds a model, else ``"linear"``."""
    return "modal" if getattr(bank, "model", None) is not None else "linear"


def kernels_for_bins(bank, method: str, bin_deg, mic_theta_deg):
    """Responses for a binned load field: ``(phi_deg, ir, weighting)``.

    ``linear`` and ``nearest`` keep the bank's own angles and responses (the bins are
    projected onto them with that weighting, :func:`~millacoustic.synthesis.project.bank_weights`).
    Any other model is evaluated at every relative angle ``(bin - mic) mod 360`` that the
    bins and microphones make, and each bin takes its own response (weighting
    ``nearest`` onto those exact angles).

    Returns
    -------
    phi_deg : ndarray, (n_k,)
        Strictly ascending in [0, 360).
    ir : ndarray, (n_k, n_taps)
        Pa per N s.
    weighting : {"linear", "nearest"}
    """
    import numpy as np

    if method in ("linear", "nearest"):
        if method not in MODELS:
            raise ParameterError(f"interpolation method {method!r} is not known")
        return bank.phi_deg, bank.ir, method
    model = get(bank, method)
    bins = np.asarray(bin_deg, dtype=np.float64)
    mics = np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64))
    phi = np.mod(bins[None, :] - mics[:, None], 360.0).ravel()
    phi[phi >= 360.0] = 0.0
    phi = np.unique(phi)
    return phi, model.response(phi), "nearest"


__all__ = [
    "BankModel",
    "LinearModel",
    "ModalModel",
    "NearestModel",
    "MODELS",
    "best",
    "get",
    "kernels_for_bins",
]
