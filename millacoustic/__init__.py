"""millac: the acoustic signal of a tumbling mill from its charge dynamics.

Stages (see ``docs/schema.md``), each a module in its package (``docs/architecture.md``):

``simulate``  DEM of the charge -> shell load field (``sim.h5``); :mod:`.dem.stage`
``fit-tf``    impact-hammer tests -> angular impulse-response bank (``bank.h5``); :mod:`.tf.stage`
``synth``     load field * bank -> on-shell pressure (``signal.h5``); :mod:`.synthesis.stage`
``compare``   periodicity, mill-order spectra and figures of two signals; :mod:`.analysis.stage`

The same stages as Python functions, for notebooks (:mod:`millacoustic.api`,
``docs/api.md``)::

    import millacoustic as mc
    sim = mc.simulate("hosseini2011", set=["simulation.duration_s=2"])
    bank = mc.fit_tf("data/hammer.h5")
    sig = mc.synth(sim, bank)
    cmp = mc.compare(sig, "data/measured.h5")
    fig = mc.plot_bank(bank)

The names below are the API's plain functions and result classes, re-exported; importing
millac loads numpy and h5py, not the stages' numerics, and changes no matplotlib setting
and no interpreter-wide import state.
"""

from ._version import __version__
from .api import (
    Bank,
    Comparison,
    Signal,
    Simulation,
    compare,
    fit_tf,
    plot_bank,
    plot_comparison,
    simulate,
    synth,
)

__all__ = [
    "Bank",
    "Comparison",
    "Signal",
    "Simulation",
    "__version__",
    "compare",
    "fit_tf",
    "plot_bank",
    "plot_comparison",
    "simulate",
    "synth",
]
