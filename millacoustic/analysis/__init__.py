"""Signal analysis for ``millac compare``: power envelope, mill orders, buzzer, acoustics.

Modules
-------
power       the power A^2 of the pressure, its envelope and normalisations
mill_orders mill orders (multiples of the rotation frequency; not the circumferential
            orders of dem/ and synthesis/): order spectrum, harmonic-comb estimate of the
            mill frequency, harmonic table, lifter order, autocorrelation cross-check
buzzer      the microphone-tracking buzzer: generator, detection of passes, notch
acoustics   Welch PSD, octave and third-octave band levels, revolution-synchronous average
wavio       reading WAV recordings
analyse     :func:`analyse`, the whole analysis of one pressure record
pair        two analysed records compared
charge      the lab-frame load profile of a sim.h5, its toe and shoulder
inputs      ``compare``'s inputs: signal files, WAV, other tools' recordings, calibration
stage       ``millac compare`` itself: two records -> compare/ folder
"""

from .analyse import Analysis, analyse
from .buzzer import BuzzerPasses, add_buzzer, detect_buzzer, notch_buzzer

__all__ = ["Analysis", "BuzzerPasses", "add_buzzer", "analyse", "detect_buzzer", "notch_buzzer"]
