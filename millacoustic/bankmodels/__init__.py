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


__all__ = ["BankModel", "LinearModel", "ModalModel", "NearestModel", "MODELS", "best", "get"]
