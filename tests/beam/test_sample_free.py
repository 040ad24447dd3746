"""The free-flight sampler against the exact propagation from the same state, sample by sample.

sample_free advances lanes of samples by recurrences re-anchored every BLOCK samples and leaves
out parts that have decayed below DROP_REL of the signal; the reference is advance_modes from
the sampler's own initial state over t_k − t_s for every sample k, which carries no state from
one sample to the next.
"""

import math

import numpy as np
import pytest

from micro_osc_sim.beam.propagate import (
    BLOCK,
    advance_modes,
    drive_response,
    free_tables,
    sample_free,
)
from micro_osc_sim.scene.load import load_scene
from micro_osc_sim.simulator import Simulator

DT = 1e-5  # s, the default laser period


@pytest.fixture(scope="module")
def beam():
    """free_beam's modal data, its drive and two output points: the contact point x_c (where
    the state's force term acts) and mid-beam."""
    sim = Simulator(load_scene("free_beam"))
    b = sim.model.beam
    x_c, x_m = sim.x_c, 0.5 * b.length
    return {"omega": b.omega, "c": b.damping_c, "b": b.piezo_coupling, "gam": b.base_coupling,
            "phic": b.phi(x_c), "kv": sim._kv, "om_d": sim._om_d, "ph": 0.3,
            "phi_p": np.vstack([b.phi(x_c), b.phi(x_m)]),
            "res_p": np.vstack([b.residual_coefficients(x_c, x_c),
                                b.residual_coefficients(x_m, x_c)])}


def _drive(m, c):
    hr, hi = np.empty(len(m["omega"])), np.empty(len(m["omega"]))
    for i, w in enumerate(m["omega"]):
        hr[i], hi[i] = drive_response(w, c, m["om_d"])
    return hr, hi


def _state(m, c, kv, a_u=0.0, seed=1):
    """A state far from steady: every mode carries a transient of about its steady size."""
    rng = np.random.default_rng(seed)
    hr, hi = _drive(m, c)
    amp = np.abs(m["b"] * kv * np.hypot(hr, hi)) + 1e-12
    q = amp * rng.normal(size=amp.size)
    qd = amp * m["omega"] * rng.normal(size=amp.size)
    # C = 0: the lags are algebraic (the forcing itself), so only a consistent z is a state.
    z = np.array([2e-6, 3e-7, 0.4]) if c > 0 else np.array([kv * math.sin(m["ph"]), 0.0, -a_u])
    return q, qd, z, hr, hi


def _run(m, c, kv, q, qd, z, hr, hi, t_s, k0, n, a_u=0.0, track=(0.0, 0.0, 0.0)):
    ts, wa, wb = np.empty(n), np.empty(n), np.empty(n)
    tab, env = free_tables(m["omega"], c, m["om_d"], DT)
    sample_free(q, qd, z, t_s, k0, DT, m["omega"], c, m["b"], m["gam"], kv, m["om_d"], m["ph"],
                hr, hi, a_u, m["phi_p"], m["res_p"], tab, env, np.array([*track, t_s]), ts, wa,
                wb)
    return ts, wa, wb


def _exact(m, c, kv, q0, qd0, z0, hr, hi, t_s, ts, ks, a_u=0.0, track=(0.0, 0.0, 0.0)):
    """w at both points at samples ks: advance_modes from the state at t_s, one call each."""
    out = np.empty((len(ks), 2))
    for row, k in enumerate(ks):
        q, qd, z = q0.copy(), qd0.copy(), z0.copy()
        advance_modes(q, qd, z, t_s, ts[k] - t_s, m["omega"], c, m["b"], m["gam"], m["phic"],
                      hr, hi, kv, m["om_d"], m["ph"], 0.0, 0.0, a_u)
        tau = ts[k] - t_s
        y = track[0] + track[1] * tau + 0.5 * track[2] * tau * tau
        out[row] = y + m["phi_p"] @ q + m["res_p"] @ z
    return out


def _check(got, ref, y, t, omega_sig):
    """Each sample within 1e-12 of each point's largest deflection, plus the resolution of the
    phase at t: the sample time t = k·dt is itself rounded (relative ε/2), and so is ω t, so two
    exact evaluations of a signal ringing at ω differ by up to about ε ω t (2.5e-12 of the
    amplitude at Ω, 1 s)."""
    w = ref - y[:, None]
    tol = (1e-12 + 2 * np.finfo(float).eps * omega_sig * t)[:, None] * np.max(np.abs(w), axis=0)
    err = np.abs(got - ref)
    assert np.all(err <= tol), f"worst error / tolerance {np.max(err / tol):.3g}"


@pytest.mark.parametrize("damped", [True, False])
def test_every_sample_of_a_1e5_sample_run_matches_the_exact_propagation(beam, damped):
    # 1 s at 1e5 Hz in one call (98 re-anchored blocks), transients in every mode, a base
    # acceleration and a moving stage; C = 0: nothing decays, so nothing is ever left out.
    c = beam["c"] if damped else 0.0
    kv, a_u, track = beam["kv"], 0.7, (1e-5, 2e-5, 1e-5)
    q, qd, z, hr, hi = _state(beam, c, kv, a_u)
    n = 100_001
    ts, wa, wb = _run(beam, c, kv, q, qd, z, hr, hi, 0.0, 0, n, a_u, track)
    np.testing.assert_array_equal(ts, np.arange(n) * DT)
    ref = _exact(beam, c, kv, q, qd, z, hr, hi, 0.0, ts, range(n), a_u, track)
    y = track[0] + track[1] * ts + 0.5 * track[2] * ts * ts
    # The signal rings at the drive (and, undamped, at mode 4 next to it).
    _check(np.column_stack([wa, wb]), ref, y, ts, beam["om_d"])


def test_no_drift_over_1e6_samples_undamped(beam):
    # 10 s in one call, C = 0, no drive: mode 1 rings for ever, so its recurrence runs
    # throughout. Its low frequency keeps the phase resolution (ε ω t ≈ 1.5e-12 at 10 s) below
    # what a recurrence that is never re-anchored drifts by (≈ 1e-11 after 1e6 steps).
    q, qd, z = np.zeros(12), np.zeros(12), np.zeros(3)
    q[0], qd[0] = 1e-9, 3e-7
    hr, hi = _drive(beam, 0.0)
    n = 1_000_000
    ts, wa, wb = _run(beam, 0.0, 0.0, q, qd, z, hr, hi, 0.0, 0, n)
    ks = np.r_[0:n:997, n - 2 * BLOCK:n]
    ref = _exact(beam, 0.0, 0.0, q, qd, z, hr, hi, 0.0, ts, ks)
    _check(np.column_stack([wa[ks], wb[ks]]), ref, np.zeros(len(ks)), ts[ks], beam["omega"][0])


@pytest.mark.parametrize("damped", [True, False])
def test_state_between_samples_and_ring_down_without_drive(beam, damped):
    # The state is given 0.3 dt before the first sample; no drive: nothing is steady, so the
    # scale for leaving parts out is only the sum of what still rings.
    c = beam["c"] if damped else 0.0
    q, qd, z, hr, hi = _state(beam, c, beam["kv"], seed=3)
    if not damped:
        z = np.zeros(3)
    t_s, k0, n = 0.7 * DT, 1, 20_000
    ts, wa, wb = _run(beam, c, 0.0, q, qd, z, hr, hi, t_s, k0, n)
    np.testing.assert_array_equal(ts, np.arange(k0, k0 + n) * DT)
    ks = np.r_[0:3 * BLOCK, 3 * BLOCK:n:7]
    ref = _exact(beam, c, 0.0, q, qd, z, hr, hi, t_s, ts, ks)
    _check(np.column_stack([wa[ks], wb[ks]]), ref, np.zeros(len(ks)), ts[ks], beam["omega"][-1])


def test_each_point_depends_only_on_its_own_coefficients(beam):
    # What is left out at one point is decided from that point alone: the laser spot's
    # samples do not change, not even in the last bit, when the other point moves.
    c, kv = beam["c"], beam["kv"]
    q, qd, z, hr, hi = _state(beam, c, kv, seed=4)
    _, wa, _ = _run(beam, c, kv, q, qd, z, hr, hi, 0.0, 0, 5000)
    other = dict(beam)
    other["phi_p"] = np.vstack([beam["phi_p"][0], 0.3 * beam["phi_p"][1]])
    other["res_p"] = np.vstack([beam["res_p"][0], 5.0 * beam["res_p"][1]])
    _, wa2, _ = _run(other, c, kv, q, qd, z, hr, hi, 0.0, 0, 5000)
    np.testing.assert_array_equal(wa, wa2)


def test_state_is_not_touched(beam):
    c, kv = beam["c"], beam["kv"]
    q, qd, z, hr, hi = _state(beam, c, kv, seed=5)
    before = (q.copy(), qd.copy(), z.copy())
    _run(beam, c, kv, q, qd, z, hr, hi, 0.0, 0, 3000)
    for a, b in zip(before, (q, qd, z), strict=True):
        np.testing.assert_array_equal(a, b)
