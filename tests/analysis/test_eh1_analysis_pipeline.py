"""The EH1 analysis pipeline end to end, at a non-default truth: recovery, summary, figures, replay."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ltpda_py.cli import main

TRUTH = {"heat_capacity_scale": 0.85, "joint_conductance_scale": 1.3, "mount_conductance_scale": 0.7,
         "heater_efficiency": 1.06, "rp_scale": 0.75, "rm_scale": 1.3}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, repo_root):
    out = tmp_path_factory.mktemp("eh1_analysis")
    code = main(["run", str(repo_root / "pipelines" / "eh1_analysis.py"), "--out", str(out),
                 "--set", f"truth={TRUTH!r}", "--set", "seed=7", "--set", "total=10000.0", "--set", "mesh=0.046",
                 "--set", "n_samples=40", "--set", "mcmc_steps=300", "--set", "mcmc_force_steps=1000"])
    assert code == 0
    return out


def test_every_parameter_is_recovered_within_its_uncertainty(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    params = summary["parameters"]
    assert set(params) >= set(TRUTH) | {"k_x", "force_scale_combination"}
    for name, p in params.items():
        if name in TRUTH:
            assert p["true"] == TRUTH[name]
        assert set(p) >= {"true", "estimate", "sigma"}
        assert p["sigma"] > 0 and abs(p["estimate"] - p["true"]) < 4 * p["sigma"], (name, p)
    # the fit started at the nominal values (1.0), far from this truth in units of sigma
    assert all(abs(1.0 - TRUTH[k]) > 100 * params[k]["sigma"] for k in TRUTH if k.endswith("scale") and
               not k.startswith(("rp", "rm")))


def test_degeneracy_and_propagation_are_reported(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    forces = summary["forces"]
    assert forces["degenerate"] and forces["max_abs_correlation"] > 0.99
    assert set(forces["degenerate_direction"]) == {"rp_scale", "rm_scale"}
    assert 0.9 < summary["thermal_fit"]["chi2/dof"] < 1.1 and 0.9 < forces["chi2/dof"] < 1.1
    corr = np.array(summary["thermal_fit"]["correlation"])
    assert corr.shape == (4, 4) and np.allclose(np.diag(corr), 1.0)
    prop = summary["propagation"]
    # 40 draws: the sampled sigma has a relative error of about 11 %
    assert prop["median over channels |rms(sigma_linear) / rms(sigma_sampled) - 1|"] < 0.3
    assert prop["dT_x: rms of (resim - true) / sigma"] < 4


def test_mcmc_posteriors_agree_with_the_fits(run_dir):
    # the problem is near-linear: the emcee posterior of each fit must be its Gaussian estimate,
    # mean within the Monte-Carlo error (from the chain's own autocorrelation time), width
    # within the relative error of a sample sigma of that many effective samples
    summary = json.loads((run_dir / "summary.json").read_text())
    for key, names in (("thermal", 4), ("forces", 2)):
        mc = summary["mcmc"][key]
        assert len(mc["names"]) == names and mc["seed"] == "7"
        assert 0.2 < mc["acceptance_fraction"] < 0.9
        err = np.array(mc["mc error of the mean / sigma"])
        assert np.all(err < 0.2), err
        assert np.all(np.abs(mc["(posterior mean - estimate) / sigma"]) < 5 * err), mc
        assert np.all(np.abs(np.array(mc["posterior sigma / sigma"]) - 1) < 5 * err), mc


def test_chains_are_saved_with_the_results(run_dir):
    import ltpda_py as lp

    res = lp.load(run_dir / "results.nc")
    post = res["mcmc_thermal"]["posterior"]
    assert post.model["nsteps"] == 300 and post.model["nwalkers"] == 12 and post.model["seed"] == "7"
    assert res["mcmc_thermal"]["chain:heater_efficiency"].value.shape == (300, 12)
    assert res["mcmc_forces"]["chain:rp_scale"].value.shape == (1000, 32)
    assert len(post.model["autocorr_time"]) == 4


def test_figures_are_written(run_dir):
    for name in ("data_vs_model", "residuals", "residual_asd", "resimulated_dT", "corner_thermal", "corner_forces"):
        assert (run_dir / f"{name}.png").stat().st_size > 10_000


def test_results_replay_bit_exactly(run_dir, capsys):
    assert main(["replay", str(run_dir / "results.nc")]) == 0
    out = capsys.readouterr().out
    assert "DIFFERS" not in out and "objects replayed" in out
