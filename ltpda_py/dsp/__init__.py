"""Signal processing on analysis objects: waveforms, noise, selection, spectra, filters, fits."""

from . import filters, fit, noise, plot, select, spectral, timeops, waveform
from . import methods as methods  # attaches the dsp methods to core's classes
from .filters import Filter
from .select import join, split

__all__ = ["noise", "waveform", "select", "split", "join", "spectral", "timeops", "filters", "fit", "plot",
           "Filter"]
