"""Signal processing on analysis objects: waveforms, noise, selection, spectra, filters, fits."""

from . import cleaning as cleaning
from . import confidence as confidence
from . import correlation as correlation
from . import dtfe as dtfe
from . import filters, fit, noise, plot, select, spectral, timeops, waveform
from . import fourier as fourier
from . import members as members
from . import methods as methods  # attaches the dsp methods to core's classes
from . import pzmodel as pzmodel
from . import reductions as reductions
from . import spectral_v1 as spectral_v1  # version 1 of the estimators, to replay old files
from . import spectrogram as spectrogram
from . import timegrid as timegrid
from .filters import Filter
from .select import join, split

__all__ = ["noise", "waveform", "select", "split", "join", "spectral", "timeops", "filters", "fit", "plot",
           "Filter"]
__all__ += ["cleaning", "confidence", "correlation", "dtfe", "fourier", "members", "pzmodel", "reductions",
            "spectral_v1", "spectrogram", "timegrid"]
