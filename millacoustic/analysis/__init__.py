"""Signal analysis for ``millac compare``: power envelope, mill orders, buzzer, acoustics.

Modules
-------
power       the power A^2 of the pressure, its envelope and normalisations
orders      order spectrum, harmonic-comb estimate of the mill frequency, harmonic table,
            lifter order, autocorrelation cross-check
buzzer      the microphone-tracking buzzer: generator, detection of passes, notch
acoustics   Welch PSD, octave and third-octave band levels, revolution-synchronous average
wavio       reading WAV recordings
analyse     :func:`analyse`, the whole analysis of one pressure record
"""

from .analyse import Analysis, analyse
from .buzzer import BuzzerPasses, add_buzzer, detect_buzzer, notch_buzzer

__all__ = ["Analysis", "BuzzerPasses", "add_buzzer", "analyse", "detect_buzzer", "notch_buzzer"]
