"""Gear condition indicators on time-synchronous averages, and planetary-gear methods.

============== ===================================================================================
module         owns
============== ===================================================================================
``tsa``        time-synchronous averaging; regular, residual and difference signals
``metrics``    RMS, crest factor, kurtosis, FM0, FM4, M6A, M8A, energy ratio, NA4, NA4*, NB4,
               energy operator, sideband level factor, sideband index (each formula + source)
``planetary``  planet separation (McFadden), planetary sideband ratios (Blunt & Keller 2006),
               the full indicator table of a signal
============== ===================================================================================
"""

from epicycle.signals.indicators.metrics import (crest_factor, energy_operator, energy_ratio, fm0, fm4, kurtosis,
                                                 m6a, m8a, na4, na4_star, nb4, rms, sideband_index,
                                                 sideband_level_factor)
from epicycle.signals.indicators.planetary import indicator_table, planet_separation, planetary_sideband_ratio
from epicycle.signals.indicators.tsa import TSA, difference_signal, regular_signal, residual_signal, tsa

__all__ = ["TSA", "tsa", "regular_signal", "residual_signal", "difference_signal", "rms", "crest_factor",
           "kurtosis", "fm0", "fm4", "m6a", "m8a", "energy_ratio", "na4", "na4_star", "nb4", "energy_operator",
           "sideband_level_factor", "sideband_index", "planet_separation", "planetary_sideband_ratio",
           "indicator_table"]
