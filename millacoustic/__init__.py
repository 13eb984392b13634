"""millac: the acoustic signal of a tumbling mill from its charge dynamics.

Stages (see ``docs/schema.md``):

``simulate``  DEM of the charge -> shell load field (``sim.h5``)
``fit-tf``    impact-hammer tests -> angular impulse-response bank (``bank.h5``)
``synth``     load field * bank -> on-shell pressure (``signal.h5``)
``compare``   periodicity, order spectra and figures of two signals

The same stages as Python functions, for notebooks (:mod:`millacoustic.api`,
``docs/api.md``)::

    import millacoustic as mc
    sim = mc.simulate("hosseini2011", set=["simulation.duration_s=2"])
    bank = mc.fit_tf("data/hammer.h5")
    sig = mc.synth(sim, bank)
    cmp = mc.compare(sig, "data/measured.h5")
    fig = mc.plot_bank(bank)

Importing millac is light (the API is loaded on first use) and changes no matplotlib
setting.
"""

from ._version import __version__

_API = (
    "Bank",
    "Comparison",
    "Signal",
    "Simulation",
    "compare",
    "fit_tf",
    "plot_bank",
    "plot_comparison",
    "simulate",
    "synth",
)

__all__ = ["__version__", *_API]


def _install_stage_modules() -> None:
    """Make the stage modules ``millacoustic.simulate``, ``.fit_tf``, ``.synth`` and
    ``.compare`` callable.

    They share their names with the API functions: once a stage module is imported, it
    is what ``millacoustic.fit_tf`` names (Python sets the package attribute). Calling it
    calls the API function, so ``millacoustic.fit_tf(...)`` works whichever was loaded
    first, and ``millacoustic.fit_tf.fit_bank`` still reaches the module.
    """
    import importlib.abc
    import importlib.machinery
    import sys
    import types

    class StageModule(types.ModuleType):
        def __call__(self, *args, **kwargs):
            from . import api

            return getattr(api, self.__name__.rsplit(".", 1)[1])(*args, **kwargs)

    names = {f"{__name__}.{n}" for n in ("simulate", "fit_tf", "synth", "compare")}

    class Finder(importlib.abc.MetaPathFinder):
        def find_spec(self, fullname, path, target=None):
            if fullname not in names:
                return None
            spec = importlib.machinery.PathFinder.find_spec(fullname, path)
            if spec is None or spec.loader is None:
                return spec
            run = spec.loader.exec_module

            def exec_module(module, run=run):
                module.__class__ = StageModule
                run(module)

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, Finder())


_install_stage_modules()


def __getattr__(name: str):
    if name in ("simulate", "fit_tf", "synth", "compare"):
        # the stage module itself, callable: a module to ``from millacoustic import synth``
        # as before, the API function to ``millacoustic.synth(...)``
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'millacoustic' has no attribute {name!r}")
