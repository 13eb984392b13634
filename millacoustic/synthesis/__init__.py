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
engine
    the block loop and :func:`synthesize`, the array-level entry point.
wav
    a normalised 16-bit WAV of one microphone, written block by block.
"""
