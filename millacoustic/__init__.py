"""millac: the acoustic signal of a tumbling mill from its charge dynamics.

Stages (see ``docs/schema.md``):

``simulate``  DEM of the charge -> shell load field (``sim.h5``)
``fit-tf``    impact-hammer tests -> angular impulse-response bank (``bank.h5``)
``synth``     load field * bank -> on-shell pressure (``signal.h5``)
``compare``   periodicity, order spectra and figures of two signals
"""

from ._version import __version__

__all__ = ["__version__"]
