"""Rigid track: the Monte Carlo car-body acceleration PSD against |H(ω)|² S_t(ω)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

import maglev_jax as mj
from maglev_jax.solvers import fast
from maglev_jax.solvers.frequency import body_accel_psd, body_accel_rms, body_accel_transfer
from maglev_jax.model.profiles import ProfileGenerator

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_frequency")

V = 100.0


def test_transfer_function_limits():
    """Static limit: a slowly varying profile moves the body with it (|H| → ω² · 1);
    the four inputs add with their delays."""
    car = mj.paper_car()
    w = jnp.array([1e-3, 1e-2])
    H = body_accel_transfer(car, w, V)
    np.testing.assert_allclose(np.abs(H), np.asarray(w) ** 2, rtol=1e-3)


@pytest.fixture(scope="module")
def rough_runs():
    psd = mj.spectra.PowerLaw(A=4.032e-7, w=2.0, wavelength_min=2.0, wavelength_max=100.0)
    g = mj.make_guideway(40, 24.768, rigid=True)  # 991 m of rigid track, 9.9 s at 100 m/s
    car = mj.paper_car()
    # fixed amplitudes (random phases and wavenumbers only): the same expected PSD as the default
    # Gaussian profiles with far less scatter of each realization's bin power, so that the mean
    # PSD over 48 realizations tests the transfer function to a few per cent
    gen = ProfileGenerator.covering(psd, g, car, V, 0.0, amplitudes="fixed")
    solver = mj.SolverConfig(rtol=1e-7, atol=1e-11, n_save=5001)
    # 48 runs of 9.9 s: their run, not the compilation, dominates, so the program is compiled with
    # the fast engine's XLA options (LLVM level 1), not the session's level 0 (25 s instead of 60 s)
    run = jax.jit(jax.vmap(lambda k: mj.simulate(g, car, V, irregularity=gen(k), tail_s=0.0,
                                                 solver=solver).car_body_accel[:, 0]),
                  compiler_options=fast.compiler_options())
    keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.PRNGKey(3), r))(jnp.arange(48))
    acc = np.asarray(run(keys))
    t1 = float(mj.window(g, car, V, 0.0))
    dt = t1 / (solver.n_save - 1)
    keep = acc[:, int(2.0 / dt):]  # drop the start-up transient (body damping ratio ≈ 0.3 at 0.77 Hz)
    return psd, car, keep, dt


def welch_expectation(psd_of_f, f_k, nperseg, fs, oversample=32):
    """Expected one-sided Welch estimate (Hann window, density scaling) of a process
    with one-sided PSD ``psd_of_f``: the PSD seen through the window's spectral kernel,
    E P(f_k) = ∫_0^∞ S(f) [K(f_k − f) + K(f_k + f)] df, K(ν) = |Σ w_n e^{−2πiνn/fs}|² / (fs Σ w²)."""
    win = scipy.signal.get_window("hann", nperseg)
    M = nperseg * oversample
    K = np.abs(np.fft.fft(win, M)) ** 2 / (fs * np.sum(win**2))  # K at ν = j fs / M (periodic)
    df = fs / M
    j = np.arange(1, M // 2)
    S = psd_of_f(j * df)
    m = np.rint(np.asarray(f_k) / df).astype(int)[:, None]
    return (K[(m - j) % M] + K[(m + j) % M]) @ S * df


def test_mean_psd_matches_transfer_function(rough_runs):
    psd, car, acc, dt = rough_runs
    nperseg = 1024
    f, P = scipy.signal.welch(acc, fs=1.0 / dt, nperseg=nperseg, axis=-1)
    mean = P.mean(0) / (2 * np.pi)  # one-sided per rad/s
    w = 2 * np.pi * f
    om_lo0, om_hi0 = (V * float(b) for b in psd.band())
    sel0 = (w > 1.5 * om_lo0) & (w < 0.9 * om_hi0)

    def psd_hz(fr):  # one-sided per Hz
        return 2 * np.pi * np.asarray(body_accel_psd(car, psd, jnp.asarray(2 * np.pi * fr), V))

    pred = np.zeros_like(w)
    pred[sel0] = welch_expectation(psd_hz, f[sel0], nperseg, 1.0 / dt) / (2 * np.pi)
    om_lo, om_hi = (V * float(b) for b in psd.band())
    # compare in log-spaced bins well inside the band (Welch leakage smears the edges): within
    # 10 %, and within 4 standard errors of the mean over the realizations (estimated from them)
    # plus 2 % for the Welch estimate's bias.
    # The prediction is |H|² S_t seen through the same Welch window (its leakage matters next to
    # the band edge, where the response is largest).
    per_run = P / (2 * np.pi)
    edges = np.geomspace(1.5 * om_lo, 0.9 * om_hi, 8)
    ratios, errors = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (w >= lo) & (w < hi)
        assert sel.sum() >= 2
        r_k = per_run[:, sel].sum(1) / pred[sel].sum()
        ratios.append(mean[sel].sum() / pred[sel].sum())
        errors.append(np.std(r_k, ddof=1) / np.sqrt(r_k.size))
    print("bin ratios MC / |H|² S_t:", np.round(ratios, 3), "standard errors:", np.round(errors, 3))
    assert all(0.9 < r < 1.1 for r in ratios), ratios
    assert all(abs(r - 1) < 4 * e + 0.02 for r, e in zip(ratios, errors)), (ratios, errors)


def test_rms_matches_transfer_function(rough_runs):
    psd, car, acc, dt = rough_runs
    mc = np.sqrt(np.mean(acc**2))
    fd = float(body_accel_rms(car, psd, V))
    print(f"car-body RMS: Monte Carlo {mc:.5f}, transfer function {fd:.5f} m/s^2 ({mc / fd - 1:+.2%})")
    assert mc == pytest.approx(fd, rel=0.05)
