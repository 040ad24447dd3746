"""Ensemble statistics, the period measure of finding 3, the release outcome (issue 13)."""

import math

import numpy as np
import pytest
from scipy import stats

from micro_osc_sim.analysis.ensemble import (
    FINDINGS,
    ensemble_items,
    mean_ci,
    member_phases,
    paired_proportion_test,
    proportion_ci,
    run_member,
    summarize,
)
from micro_osc_sim.interfaces.states import CONTACT, DIVING, FLYING
from micro_osc_sim.outcome import classify, free_on_substrate, holds
from micro_osc_sim.signals import mean_period, peak_period

F_D = 3598.015798478478


def test_member_phases_cover_one_period_uniformly():
    ph = member_phases(64)
    assert len(ph) == 64 and ph[0] > 0 and ph[-1] < 2 * math.pi
    assert np.allclose(np.diff(ph), 2 * math.pi / 64)
    with pytest.raises(ValueError):
        member_phases(0)


def test_mean_ci_is_the_student_t_interval():
    x = [1.0, 2.0, 4.0, 7.0, float("nan")]
    st = mean_ci(x)
    xs = np.array(x[:4])
    half = stats.t.ppf(0.975, 3) * xs.std(ddof=1) / 2.0
    assert st["n"] == 4 and st["mean"] == pytest.approx(3.5)
    assert st["ci95"] == pytest.approx([3.5 - half, 3.5 + half])
    # coverage: over many normal samples of 20 the interval holds the mean ~95 % of the time
    rng = np.random.default_rng(1)
    hits = sum(lo <= 0.0 <= hi for lo, hi in
               (mean_ci(rng.normal(0, 1, 20))["ci95"] for _ in range(2000)))
    assert 0.93 < hits / 2000 < 0.97


@pytest.mark.parametrize("k,n", [(0, 64), (64, 64), (20, 64), (1, 10), (0, 3), (10, 10), (13, 13)])
def test_wilson_interval(k, n):
    st = proportion_ci(k, n)
    z = stats.norm.ppf(0.975)
    p = k / n
    # the Wilson bounds are the two roots of (p − q)² = z² q (1 − q)/n
    for q in st["ci95"]:
        if 0 < q < 1:
            assert (p - q) ** 2 == pytest.approx(z * z * q * (1 - q) / n, rel=1e-9)
    assert 0.0 <= st["ci95"][0] <= p <= st["ci95"][1] <= 1.0  # (10, 10): hi was 1 - 1 ulp
    if k == 0:
        assert st["ci95"] == [0.0, pytest.approx(z * z / (n + z * z))]


def test_peak_period_sees_what_the_moving_mean_cannot():
    t = np.arange(0, 0.005, 1e-6)
    y = np.sin(2 * np.pi * F_D * t + 0.3)
    assert peak_period(t, y, F_D / 2, 2 * F_D) * F_D == pytest.approx(1.0, abs=1e-5)
    # a 0.3 % faster line under a strong low mode (a lower mode excited by the impacts)
    y2 = np.sin(2 * np.pi * 1.003 * F_D * t) + 3 * np.sin(2 * np.pi * F_D / 9 * t + 1)
    assert peak_period(t, y2, F_D / 2, 2 * F_D) * F_D == pytest.approx(1 / 1.003, abs=2e-5)
    assert abs(mean_period(t, y2) * F_D - 1 / 1.003) > 0.5  # the old crossing count is lost


@pytest.mark.parametrize("s_eo,s_os,out", [
    (FLYING, CONTACT, "released"), (FLYING, DIVING, "released"),
    (CONTACT, FLYING, "carried"), (DIVING, FLYING, "carried"),
    (FLYING, FLYING, "lost"), (CONTACT, CONTACT, "held"), (DIVING, CONTACT, "held")])
def test_outcome_from_the_interface_states(s_eo, s_os, out):
    assert classify(s_eo, s_os) == out
    assert classify(s_eo, s_os, sphere_present=False) == "none"


@pytest.mark.parametrize("s_eo", [FLYING, DIVING, CONTACT])
@pytest.mark.parametrize("s_os", [FLYING, DIVING, CONTACT])
def test_held_by_the_substrate_and_free_on_it_are_two_concepts(s_eo, s_os):
    """``holds``: a bridge or contact (the outcomes); ``free_on_substrate``: ObjectState's
    on_substrate, solid contact with the substrate and nothing on the end-effector."""
    assert holds(s_os) == (s_os in (DIVING, CONTACT))
    assert free_on_substrate(s_eo, s_os) == (s_os == CONTACT and s_eo == FLYING)
    if free_on_substrate(s_eo, s_os):
        assert classify(s_eo, s_os) == "released"
    if (s_eo, s_os) == (FLYING, DIVING):  # released by a bridge alone: not on_substrate
        assert classify(s_eo, s_os) == "released" and not free_on_substrate(s_eo, s_os)


def test_release_scene_reports_its_outcome_as_an_event_and_in_sweep_rows():
    """One member of approach_5v: the outcome event at the scene's end matches the final
    states, and the ensemble row carries it."""
    from micro_osc_sim.scene.load import load_scene
    from micro_osc_sim.simulator import Simulator

    sim = Simulator(load_scene("approach_5v"))
    s = sim.run()
    ev = [e for e in sim.events if e.kind == "outcome"]
    assert len(ev) == 1 and ev[0].t == pytest.approx(0.045)
    assert ev[0].detail["outcome"] == sim.outcome() == classify(sim.s_eo, sim.s_os)
    assert sim.outcome() in ("released", "carried", "lost")  # retracted 20 µm: not held
    assert sim.stage.state(sim.t)[0][1] == pytest.approx(-2e-5)  # the retract happened
    assert any(e.kind == "outcome" for e in s.events)
    item = ensemble_items(2, (5,), kinds=("release",))[0]
    row = run_member(item)
    assert row["status"] == "ok" and row["outcome"] in ("released", "carried", "lost")
    # The substrate's findings, as a paper member's row has them (the same function).
    assert 0.0 < row["held_by_substrate_fraction"] <= 1.0
    assert row["lift_offs"] >= 0 and row["no_lift_off"] == (row["lift_offs"] == 0)
    summ = summarize([row, dict(row, phase=1.0)], (5,))
    assert summ["release_probability"]["5"]["n"] == 2


def test_json_tables_keep_inf_and_nan_readable(tmp_path):
    """An infinite approach speed (the paper's jump) must survive the data files: the project's
    one spelling of inf/nan (record.recorder.json_safe), numpy scalars as numbers."""
    import json

    from micro_osc_sim.analysis.ensemble import write_json

    p = tmp_path / "t.json"
    write_json(p, {"speed": math.inf, "x": float("nan"), "n": np.int64(3), "ok": np.bool_(True),
                   "rows": [np.float64(0.5)]}, indent=None)
    assert json.loads(p.read_text()) == {"speed": "inf", "x": "nan", "n": 3, "ok": True,
                                         "rows": [0.5]}


# A name's unit suffix is its unit: findings in the unit shown in findings.json, member rows SI.
SUFFIX_UNIT = {"_um": "µm", "_us": "µs", "_nm": "nm"}
SI = {"µm": ("_m", 1e6), "µs": ("_s", 1e6), "nm": ("_m", 1e9), "-": ("", 1.0)}


@pytest.mark.parametrize("name", list(FINDINGS))
def test_a_findings_name_and_its_member_key_carry_their_units(name):
    f = FINDINGS[name]
    unit = next((u for s, u in SUFFIX_UNIT.items() if name.endswith(s)), "-")
    assert f.unit == unit, (name, f.unit)
    suffix, scale = SI[unit]
    assert f.scale == scale
    if suffix:
        assert f.member_key == name.rsplit("_", 1)[0] + suffix
    else:
        assert f.member_key == name


def test_a_paper_member_row_is_si_and_the_findings_scale_it():
    """One paper_5v member: its row holds every paper finding's member key, the laser's free
    amplitude in metres (the drive component 0.2 µm at 5 V), and summarize shows it in µm."""
    item = ensemble_items(1, (5,), kinds=("paper",))[0]
    row = run_member(item)
    assert row["status"] == "ok", row
    assert {f.member_key for n, f in FINDINGS.items() if n != "release_probability"} <= set(row)
    assert row["free_amplitude_lockin_laser_m"] == pytest.approx(0.2e-6, rel=0.02)
    assert 0.2e-6 < row["free_amplitude_laser_m"] < 1e-6
    assert 1e-9 < row["max_compression_m"] < 1e-6
    assert abs(row["period_change_s"]) < 1e-7  # s: a few ns of the 277.9 µs period
    summ = summarize([row], (5,))
    assert summ["free_amplitude_laser_um"]["5"]["mean"] == row["free_amplitude_laser_m"] * 1e6
    assert summ["max_compression_nm"]["5"]["mean"] == row["max_compression_m"] * 1e9
    assert summ["period_change_us"]["5"]["mean"] == row["period_change_s"] * 1e6


@pytest.mark.parametrize("b,c", [(0, 0), (3, 0), (0, 5), (2, 7), (6, 6), (1, 11)])
def test_paired_proportion_test_is_the_exact_mcnemar_test(b, c):
    # by hand: two-sided, twice the smaller tail of Binomial(b + c, 1/2), at most 1
    n = b + c
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2 ** n if n else 0.5
    assert paired_proportion_test(b, c) == pytest.approx(min(1.0, 2 * tail), rel=1e-12)
    assert paired_proportion_test(b, c) == paired_proportion_test(c, b)


def test_paired_proportion_test_refuses_negative_counts():
    with pytest.raises(ValueError, match="b = -1"):
        paired_proportion_test(-1, 2)
