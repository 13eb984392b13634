"""The virtual lab: stand-ins for a lab's measurements, labelled synthetic everywhere.

:mod:`.shellmodel`
    A thin-ring modal model of the shell (known true impulse response) and the synthetic
    impact-hammer test made from it.
:mod:`.experiment`
    The independent virtual experiment (another seed, speed and the true response) that
    writes the "measured" recording, and ``make_example_data`` behind ``millac example-data``.

The lab sits on top of the stages (it runs ``simulate`` and ``synth``); no stage imports it.
Its mill configuration is the package data :mod:`millacoustic.configs` (``hosseini2011``).
"""
