"""The numerics of ``millac synth``: Eq. 17 of Hosseini et al. (2011), block by block.

Modules
-------
project
    load-field bins -> linear weights on the bank angles (one matrix per microphone).
convolve
    streaming overlap-add FFT convolution summed over bank angles, and the zero-phase
    high-pass that keeps the quasi-static load out of the hammer-measured response.
resample
    block-wise polyphase resampling of the load field to the bank's sample rate.
pulses
    impulse (Eq. 6) and Hertz pulse models of the collisions in ``/events``.
blocks
    the block loop and the one composition of Eq. 17 (:class:`~.blocks.Plan`,
    :func:`~.blocks.stream`) that the stage and :func:`~.blocks.synthesize` run.
orders
    Eq. 17 at exact angles through *circumferential* orders ``cos(n theta)`` of the load
    (not the mill orders of :mod:`millacoustic.analysis.mill_orders`).
channels, slices
    the exact-angle recording's channels; 2D slices combined as independent slices.
stage
    ``millac synth`` itself: sim.h5 + bank.h5 -> signal.h5.
wav
    a normalised 16-bit WAV of one microphone, written block by block.
"""
