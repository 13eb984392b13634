"""Defaults that a library function and its command-line option share: each written once.

The library functions take these as their keyword defaults (``simulate(threads=THREADS)``)
and the click options read them from here, so ``millac simulate`` and
``millacoustic.dem.stage.simulate`` cannot disagree; ``tests/test_cli_defaults.py`` checks
every option of every command against the function it calls. This module imports nothing,
so that ``millac --help`` stays quick. The defaults of the configuration keys are declared
with their keys in :mod:`millacoustic.config`.
"""

from __future__ import annotations

#: threads of the DEM time loop; 0: all the cores numba may use, each stretch of steps on
#: the threads or on one, whichever ran faster when last tried (a machine busy with other
#: jobs). The results are bit-identical for any count (:mod:`millacoustic.dem.threads`).
THREADS = 0

#: DEM runs per state of a library (seeds 0, 1, ...): two give 20-30 % less filling error
#: than one on 20-60 s recordings (docs/infer.md)
SEEDS = 2
#: the library's run settings (:data:`millacoustic.inverse.library.LIBRARY_PROFILES`):
#: ``inverse``, 3D at dt 1e-4 s, 8 s recorded after 3 s of settling, whatever the
#: config's own run settings (a 2D slice biases the shoulder by 6 deg and the power by
#: 16 %, docs/infer.md); ``config``: the config's settings as they are
LIBRARY_PROFILE = "inverse"
#: how the library hears its runs (synth's pulse model): each collision event a Hertz pulse;
#: ``load`` hears the load field alone, as a DEM without collision events (LAMMPS) is heard
LIBRARY_PULSE = "hertz"
#: the pulse models a library can hear its runs with
LIBRARY_PULSES = ("hertz", "load")
#: fillings of a library, ``A:B:N`` (N values from A to B), bulk volume fraction
FILLINGS = "0.2:0.4:5"
#: speeds of a library, ``A:B:N``, fractions of the critical speed
SPEED_FRACTIONS = "0.6:0.8:5"

#: fit-tf's mirror symmetry G(phi) = G(360 - phi): ``auto`` tests it on the mirrored pairs
#: against the hit-to-hit scatter and applies it if they agree; ``on``; ``off``
SYMMETRY = "auto"
#: fit-tf's regularisation of the deconvolution: ``auto``, ``fixed`` or ``none``
REGULARISATION = "auto"

#: compare: the mill frequency is searched within nominal x (1 +- this), relative
SEARCH_WINDOW = 0.15
#: compare: no period is reported when it differs from the stated speed by more, relative
SPEED_TOLERANCE = 0.05
#: compare, a WAV's calibrator recording: the calibrator's usual level, dB re 20 uPa
CALIBRATOR_DB = 94.0
#: and its frequency, Hz
CALIBRATOR_HZ = 1000.0

#: calibrate: rounds of sequential design after the space-filling one
CALIBRATE_ROUNDS = 2
#: calibrate: simulations per round of sequential design
CALIBRATE_BATCH = 4
#: calibrate: seed of the design and of the runs
CALIBRATE_SEED = 0
