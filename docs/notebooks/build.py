"""Write the example notebooks (unexecuted) from the cell sources below: ``python docs/notebooks/build.py``.

The notebooks are the source of truth a user opens; this script only keeps them tidy. The
test suite executes each notebook with nbclient (``tests/test_notebooks.py``), so they never rot.
"""

from __future__ import annotations

from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent

NOTEBOOKS = {
    "01_heater_to_force.ipynb": [
        ("md", "# From heater to force: the EH1 experiment\n\nHeaters on the Electrode Housing → thermal "
               "state-space model → facet temperatures → radiation-pressure and radiometer forces and torques "
               "on the test mass → acceleration against the LPF requirement (Gibert et al., Table 4). Every "
               "result carries its history."),
        ("code", "import sys, pathlib\nimport ltpda_py as lp\n"
                 "here = pathlib.Path.cwd()\n"
                 "root = next(p for p in [here, *here.parents] if (p / 'pipelines').is_dir())\n"
                 "sys.path.insert(0, str(root / 'pipelines'))\nimport eh1_heater_experiment as eh1"),
        ("md", "A coarse mesh (24 mm base) keeps this quick; the pipeline's default is 12 mm."),
        ("code", "res = eh1.run(mesh=0.024)\nres['F_x']"),
        ("code", "results = lp.Collection([o if o.name == k else o.with_name(k) for k, o in res.items()])\n"
                 "summary = eh1.summary(results)\n"
                 "{k: summary[k] for k in ('SNR a_x (1-30 mHz)', 'heater power for SNR target [W]')}"),
        ("code", "res['a_x'].plot(title='TM acceleration along x')"),
        ("md", "The whole chain that made the acceleration, drawn from its history:"),
        ("code", "lp.show(res['a_x'])"),
    ],
    "02_replay_published_result.ipynb": [
        ("md", "# Replaying and checking a published result\n\nA results file is all you need: load it, "
               "replay every object from its history, export a script, and see that tampering is caught."),
        ("code", "import numpy as np, tempfile, pathlib, h5py\nimport ltpda_py as lp\n"
                 "tmp = pathlib.Path(tempfile.mkdtemp())"),
        ("code", "sig = lp.waveform.sine(fs=10, nsecs=200, f=0.5, amplitude=1e-9, units='m', name='sig')\n"
                 "noise = lp.noise.white(fs=10, nsecs=200, sigma=1e-10, units='m', seed=42, name='noise')\n"
                 "x = (sig + noise).with_name('x')\nspec = x.asd(window='hanning', navs=8).with_name('asd_x')\n"
                 "lp.save(lp.Collection([x, spec]), tmp / 'published.nc')"),
        ("code", "back = lp.load(tmp / 'published.nc')   # every hash verified\nback"),
        ("code", "again = lp.replay(back['asd_x'])        # bit-exact, or ReplayError\n"
                 "np.array_equal(again.y, back['asd_x'].y)"),
        ("code", "print(back['asd_x'].history.to_script()[:600])"),
        ("md", "Edit one number in the file and load it again:"),
        ("code", "with h5py.File(tmp / 'published.nc', 'r+') as f:\n"
                 "    ys = []\n    f['data'].visit(lambda p: ys.append(p) if p.split('/')[-1] == 'y' else None)\n"
                 "    f['data'][ys[0]][0] += 1e-12       # one sample of the stored data\n"
                 "try:\n    lp.load(tmp / 'published.nc')\nexcept lp.TamperError as exc:\n    print('caught:', exc)"),
    ],
    "03_lpsd_noisy_telemetry.ipynb": [
        ("md", "# Spectral analysis of noisy telemetry with LPSD\n\nA temperature-like readout with a flat "
               "noise floor and 1/f noise below a corner, analysed with Welch and with the log-frequency LPSD."),
        ("code", "import numpy as np\nimport ltpda_py as lp"),
        ("code", "white = lp.noise.white(fs=1.0, nsecs=40000, sigma=1e-5, units='K', seed=3, name='T')\n"
                 "welch = white.asd(window='bh92', navs=16)\nlog = white.lasd()\nlog"),
        ("md", "For white noise the ASD is flat at sigma·sqrt(2/fs):"),
        ("code", "level = 1e-5 * np.sqrt(2 / 1.0)\nband = (log.f > 1e-3) & (log.f < 0.3)\n"
                 "float(np.median(log.y[band]) / level)"),
        ("code", "lp.dsp.plot.plot(welch, log, logx=True, logy=True, title='Welch and LPSD')"),
    ],
    "04_why_results_differ.ipynb": [
        ("md", "# Why do these two results differ?\n\n`lp.diff` aligns two histories by node id and reports "
               "the causes, from the first divergence downwards."),
        ("code", "import numpy as np\nimport ltpda_py as lp"),
        ("code", "def analysis(sigma, nfft):\n"
                 "    n = lp.noise.white(fs=10, nsecs=500, sigma=sigma, units='m', seed=7, name='readout')\n"
                 "    return (n * 2.0).psd(window='hanning', nfft=nfft).with_name('S')\n"
                 "a, b = analysis(1.0, 1000), analysis(1.5, 500)"),
        ("code", "d = lp.diff(a, b)\nprint(d)"),
        ("code", "d"),
        ("code", "lp.diff(a, analysis(1.0, 1000)).identical"),
    ],
}


def build() -> list[Path]:
    out = []
    for fname, cells in NOTEBOOKS.items():
        nb = nbformat.v4.new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nb.cells = [nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src)
                    for kind, src in cells]
        path = HERE / fname
        nbformat.write(nb, path)
        out.append(path)
    return out


if __name__ == "__main__":
    for p in build():
        print(p)
