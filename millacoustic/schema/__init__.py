"""The stage-file contract: names, units, shapes and attributes of every HDF5 file.

This package is the only place that knows the layout of the stage files (drawn as a tree
in ``docs/schema.md``): one module per stage file, all names re-exported here. Stage code
writes through :func:`stage_writer` and the ``write_*`` helpers, and reads through the ``read_*`` helpers, which validate the file and
raise :class:`~millacoustic.errors.SchemaError` naming the file and the dataset.

Layout version 1::

    sim.h5      /shell/load (n_samples, n_bins) N, /shell/bin_deg, /events/*, /mill/*,
                /balls/*, /snapshots/*
    hammer.h5   /hits/force_n, /hits/pressure_pa (n_hits, n_samples), /hits/phi_deg
    bank.h5     /bank/ir (n_angles, n_taps) Pa/(N s), /bank/phi_deg, /bank/band_hz, /quality/*
    signal.h5   /signal/pressure_pa (n_mics, n_samples) Pa, /signal/mic_theta_deg
    state.h5    /lab/angle_deg, /lab/load_n, /lab/load_uncertainty_n, /lab/dynamic_n2 (infer);
                library runs: the same /lab/* of one simulation, its state and features

Every file carries root attributes ``stage``, ``schema``, ``millac_version``, ``created``,
``creator``, ``versions`` (JSON) and, where the stage read other files, ``inputs`` (JSON
mapping of file name to SHA-256).
"""

import types as _types

from . import _contained, _core, _files, _layout, _same, bank, compare, hammer, signal, sim, state

# one face: ``schema.X`` for every name of the submodules, private helpers included
for _m in (_contained, _same, _files, _layout, _core, sim, hammer, bank, signal, compare, state):
    globals().update(
        {
            k: v
            for k, v in vars(_m).items()
            if not k.startswith("__") and not isinstance(v, _types.ModuleType)
        }
    )
del _m
