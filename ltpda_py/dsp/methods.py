"""Methods owned by ``dsp``, attached to the analysis-object classes of ``core``.

``ts.psd(...)`` is ``ltpda_py.dsp.spectral.psd(ts, ...)``, and so on: one registered operation,
one history node. The table below is the single list of which ``dsp`` operation each method
forwards to (see :mod:`ltpda_py.core.methods` for the mechanism and the layer rule).
"""

from __future__ import annotations

import numpy as np

from ..core.collection import Collection
from ..core.estimate import ParameterEstimate
from ..core.methods import attach, implements
from ..core.series import FrequencySeries as FrequencySeries
from ..core.series import Series, TimeSeries
from . import cleaning as cleaning
from . import confidence as confidence
from . import correlation as correlation
from . import dtfe as dtfe
from . import filters, fit, plot, spectral, timeops
from . import fourier as fourier
from . import members as members
from . import pzmodel as pzmodel
from . import reductions as reductions
from . import spectrogram as spectrogram
from . import timegrid as timegrid

#: method name → operation, per class.
METHODS = {
    Series: {"plot": plot.plot, "linfit": fit.linfit, "polyfit": fit.polyfit},
    Collection: {"plot": plot.plot},
    ParameterEstimate: {"eval": fit.evaluate},
    TimeSeries: {
        **{n: getattr(spectral, n) for n in ("psd", "asd", "cpsd", "tfe", "cohere", "mscohere", "lpsd", "lasd",
                                           "lcpsd", "ltfe", "lcohere")},
        **{n: getattr(timeops, n) for n in ("detrend", "resample", "interpolate", "window", "differentiate",
                                           "diff", "integrate", "delay", "timeshift", "mean", "std", "rms")},
        "filter": filters.filter,
        "filtfilt": filters.filtfilt,
    },
}

# issue 12 breadth: reductions on every series, time-grid and cleaning operations on time series,
# confidence intervals and the inverse fft on spectra, member-wise application on collections.
METHODS[Series].update({n: getattr(reductions, n) for n in reductions.__all__})
METHODS[TimeSeries].update({n: getattr(timegrid, n) for n in ("downsample", "upsample", "zeropad", "fixfs",
                                                              "heterodyne")})
METHODS[TimeSeries].update({n: getattr(cleaning, n) for n in cleaning.__all__})
METHODS[TimeSeries]["fft"] = fourier.fft
METHODS[FrequencySeries] = {"psdconf": confidence.psdconf, "ifft": fourier.ifft}
METHODS[Collection]["apply"] = members.apply
METHODS[TimeSeries].update({"xcorr": correlation.xcorr, "fftfilt": pzmodel.fftfilt,
                            "filterbank": pzmodel.filterbank})
METHODS[filters.Filter] = {"impresp": pzmodel.impresp}
METHODS[TimeSeries]["spectrogram"] = spectrogram.spectrogram
METHODS[TimeSeries]["dtfe"] = dtfe.dtfe

for _cls, _table in METHODS.items():
    for _name, _func in _table.items():
        attach(_cls, _name, _func)

# numpy functions on series (NEP 18; mechanism in core/methods.py): np.mean(ts) is ts.mean();
# np.std keeps numpy's default ddof=0 (the recorded std defaults to ddof=1, as MATLAB).
implements(np.mean, timeops.mean, cls=TimeSeries)
implements(np.std, timeops.std, cls=TimeSeries, defaults={"ddof": 0}, keywords=("ddof",))
