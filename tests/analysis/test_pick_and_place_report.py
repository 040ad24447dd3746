"""`micro-osc-sim pick-and-place`'s numbers from hand-made sweep tables: each cell's success
counts and Wilson intervals, and the convergence comparison per cell (asymmetry, voltage) and
member, from one or several tables."""

from __future__ import annotations

import json
import math

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from micro_osc_sim.analysis.ensemble import proportion_ci
from micro_osc_sim.analysis.pick_and_place import (
    SAME_MEMBER_RAD,
    cells,
    convergence,
    perturbation,
    report,
)
from micro_osc_sim.cli import main

PHASES = (0.5, 1.5, 2.5, 3.5)


SHA = "5" * 64  # the hand-made tables' base scene hash: all of one scene version


def _table(d, rows, sha=SHA):
    d.mkdir(parents=True)
    (d / "sweep.json").write_text(json.dumps({"spec": {"scene": "pick_5v"},
                                              **({"base_scene_sha256": sha} if sha else {})}))
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    pq.write_table(pa.table(cols), d / "results.parquet")
    return d / "results.parquet"


def _row(th_s, volts, phase, pick, rtol=1e-6):
    return {"endeffector.contact_angle": 0.0, "substrate.contact_angle": th_s,
            "plane.drive_amplitude": volts, "drive.phase": phase, "solver.rtol": rtol,
            "status": "ok", "step_pick": pick}


def test_cells_count_each_outcome_with_its_interval(tmp_path):
    outs = ["picked", "picked", "dropped", "picked"]
    t = _table(tmp_path / "s", [_row(0.0, 20.0, p, o) for p, o in zip(PHASES, outs, strict=True)])
    (c,), steps = cells(t)
    assert steps == [("pick", "pick")]
    st = c["steps"]["pick"]
    assert st["counts"] == {"picked": 3, "dropped": 1}
    assert st["ci95"] == proportion_ci(3, 4)["ci95"] and st["mean"] == 0.75


def test_convergence_compares_members_per_cell_over_several_tables(tmp_path):
    # Cell A (20 V, symmetric) agrees; cell B (5 V, substrate 0.5) differs at one phase.
    a = [_row(0.0, 20.0, p, o, r) for r in (1e-6, 1e-8)
         for p, o in zip(PHASES, ["picked", "dropped", "picked", "picked"], strict=True)]
    b_def = ["picked", "picked", "dropped", "dropped"]
    b_tight = ["picked", "dropped", "dropped", "dropped"]
    b = ([_row(0.5, 5.0, p, o, 1e-6) for p, o in zip(PHASES, b_def, strict=True)]
         + [_row(0.5, 5.0, p, o, 1e-8) for p, o in zip(PHASES, b_tight, strict=True)])
    conv = convergence([_table(tmp_path / "a", a), _table(tmp_path / "b", b)])
    assert conv["rtol_tight"] == 1e-8 and [c["rtol"] for c in conv["comparisons"]] == [1e-6]
    by = {(c["contact_angles_rad"]["substrate"], c["voltage_V"]): c["steps"]["pick"]
          for c in conv["comparisons"][0]["cells"]}
    assert by[(0.0, 20.0)]["same"] == 4 and by[(0.0, 20.0)]["agrees"]
    st = by[(0.5, 5.0)]
    assert (st["same"], st["n"], st["differ_phases_rad"]) == (3, 4, [1.5])
    assert (st["k_default"], st["k_tight"]) == (2, 1)
    assert st["intervals_overlap"] and not st["agrees"]  # one member differs: not converged
    # the paired test: one member succeeds at the default only, none at the tight only
    assert (st["success_default_only"], st["success_tight_only"]) == (1, 0)
    assert st["paired_test_p"] == 1.0  # 2 x P(X <= 0 | n = 1) = 1


def test_a_table_with_one_tolerance_is_refused(tmp_path):
    t = _table(tmp_path / "a", [_row(0.0, 5.0, p, "picked") for p in PHASES])
    with pytest.raises(ValueError, match="two or more solver.rtol values"):
        convergence(t)


def test_each_looser_tolerance_is_compared_with_the_tightest(tmp_path):
    outs = {1e-6: ["dropped"] * 4, 1e-7: ["picked", "picked", "picked", "dropped"],
            1e-8: ["picked"] * 4}
    rows = [_row(0.0, 20.0, p, o, rt) for rt, os in outs.items()
            for p, o in zip(PHASES, os, strict=True)]
    conv = convergence(_table(tmp_path / "a", rows))
    same = {c["rtol"]: c["cells"][0]["steps"]["pick"]["same"] for c in conv["comparisons"]}
    assert same == {1e-6: 0, 1e-7: 3}


def test_report_and_command_write_the_tables(tmp_path, capsys):
    t = _table(tmp_path / "s", [_row(0.0, 5.0, p, "picked") for p in PHASES])
    c = _table(tmp_path / "c", [_row(0.0, 5.0, p, "picked", r) for r in (1e-6, 1e-8)
                                for p in PHASES])
    data = report(t, tmp_path / "out", [c])
    assert data["convergence"]["comparisons"][0]["cells"][0]["steps"]["pick"]["agrees"]
    assert main(["pick-and-place", str(t), "--convergence", str(c),
                 "--out", str(tmp_path / "out2")]) == 0
    md = (tmp_path / "out2" / "pick_and_place.md").read_text()
    assert ("| 1e-06 | 0, 0 | 5 | pick | 4/4 | 1.00 [0.51, 1.00] | 1.00 [0.51, 1.00] | yes | "
            "1 (0/0) |") in md
    # The same table twice: its members would count twice.
    assert main(["pick-and-place", str(t), "--convergence", str(c), "--convergence", str(c),
                 "--out", str(tmp_path / "out3")]) != 0
    assert "in the convergence tables twice" in capsys.readouterr().err
    assert main(["pick-and-place", str(tmp_path / "missing.parquet"),
                 "--out", str(tmp_path / "o3")]) != 0
    assert "no such file" in capsys.readouterr().err


def test_the_paired_test_sees_a_one_sided_difference_the_intervals_miss(tmp_path):
    """32 members: 12 succeed at both tolerances, 8 at the default only, 12 at neither.
    The Wilson intervals of 20/32 and 12/32 overlap; the paired test does not: p = 2 / 2^8."""
    phases = [0.1 + 0.19 * k for k in range(32)]
    rows = ([_row(0.0, 20.0, p, "picked" if k < 20 else "dropped", 1e-6)
             for k, p in enumerate(phases)]
            + [_row(0.0, 20.0, p, "picked" if k < 12 else "dropped", 1e-8)
               for k, p in enumerate(phases)])
    t = _table(tmp_path / "c", rows)
    st = convergence(t)["comparisons"][0]["cells"][0]["steps"]["pick"]
    assert (st["success_default_only"], st["success_tight_only"]) == (8, 0)
    assert st["paired_test_p"] == pytest.approx(2 / 2 ** 8, rel=1e-12)
    assert st["intervals_overlap"] and not st["agrees"]
    assert main(["pick-and-place", str(t), "--convergence", str(t),
                 "--out", str(tmp_path / "o")]) == 0
    assert "| yes | 0.00781 (8/0) |" in (tmp_path / "o" / "pick_and_place.md").read_text()


def _place_table(d, rows, sha):
    d.mkdir(parents=True)
    (d / "sweep.json").write_text(json.dumps({"spec": {"scene": "place_5v"},
                                              **({"base_scene_sha256": sha} if sha else {})}))
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    pq.write_table(pa.table(cols), d / "results.parquet")
    return d / "results.parquet"


def _place_row(phase, pick, place, rtol):
    return {**_row(0.0, 5.0, phase, pick, rtol), "step_place": place, "step_remove": "removed"}


def test_a_table_of_another_scene_version_is_compared_only_on_the_steps_named(tmp_path):
    """Tables of two versions of a scene (the study's script changed after some step) are not
    the same members: without the steps named the comparison is refused; with them only those
    steps are compared. Here place differs at one phase between the versions: only pick is
    comparable, and it agrees."""
    new = _place_table(tmp_path / "new", [_place_row(p, "picked", "placed", 1e-6)
                                          for p in PHASES], "a" * 64)
    old = _place_table(tmp_path / "old", [_place_row(p, "picked", o, 1e-8) for p, o in
                                          zip(PHASES, ["placed", "carried", "placed", "placed"],
                                              strict=True)], None)
    with pytest.raises(ValueError, match="another version of the scene.*name the steps"):
        convergence([new, old], "a" * 64)
    # Two tables neither of which recorded a hash: their versions are unknown, so refused too.
    with pytest.raises(ValueError, match="not recorded.*name the steps"):
        convergence([old, _place_table(tmp_path / "old2", [_place_row(p, "picked", "placed",
                                                                       1e-6) for p in PHASES],
                                       None)])
    # A table without its sweep.json: one message naming the file.
    (tmp_path / "old2" / "sweep.json").unlink()
    with pytest.raises(ValueError, match="old2/sweep.json: not a sweep's record"):
        convergence([(new, None), (tmp_path / "old2" / "results.parquet", ["pick"])], "a" * 64)
    with pytest.raises(ValueError, match="'grip' is not a step of the scene"):
        convergence([(new, None), (old, ["grip"])], "a" * 64)
    conv = convergence([(new, None), (old, ["pick"])], "a" * 64)
    (cell,) = conv["comparisons"][0]["cells"]
    assert set(cell["steps"]) == {"pick"} and cell["steps"]["pick"]["agrees"]
    assert [t["steps"] for t in conv["tables"]] == [["pick", "place", "remove"], ["pick"]]
    # Without the filter the place step would have been judged as not converged.
    whole = convergence([(new, None), (old, ["pick", "place", "remove"])], "a" * 64)
    assert whole["comparisons"][0]["cells"][0]["steps"]["place"]["same"] == 3
    # One member from two tables at one rtol: allowed when they give different steps (the
    # study's release, an older table's pick), refused when a step would come twice.
    older = _place_table(tmp_path / "older", [_place_row(p, "picked", "placed", 1e-6)
                                              for p in PHASES], None)
    both = convergence([(older, ["pick"]), (new, ["place"]), (old, ["pick", "place"])],
                       "a" * 64)
    assert set(both["comparisons"][0]["cells"][0]["steps"]) == {"pick", "place"}
    with pytest.raises(ValueError, match="in the convergence tables twice"):
        convergence([(older, ["pick"]), (new, None), (old, ["pick"])], "a" * 64)
    # The command line: PATH:STEP,... and the report says which steps a table gave.
    assert main(["pick-and-place", str(new), "--convergence", str(new), "--convergence",
                 f"{old}:pick", "--out", str(tmp_path / "o")]) == 0
    md = (tmp_path / "o" / "pick_and_place.md").read_text()
    assert f"- `{old}`: only pick compared (swept from another version of the scene)" in md
    assert "| 1e-06 | 0, 0 | 5 | pick | 4/4 |" in md and "| place |" not in md


def test_a_table_without_a_tolerance_axis_is_at_its_scenes_rtol(tmp_path):
    """The study's own table (no solver.rtol axis) is the default-rtol side of a comparison:
    its rows ran at the scene's rtol, 1e-6, and only the tight members need running."""
    study = [{k: v for k, v in _row(0.0, 20.0, p, o).items() if k != "solver.rtol"}
             for p, o in zip(PHASES, ["picked", "dropped", "picked", "picked"], strict=True)]
    tight = [_row(0.0, 20.0, p, o, 1e-8)
             for p, o in zip(PHASES, ["picked", "picked", "picked", "picked"], strict=True)]
    conv = convergence([_table(tmp_path / "s", study), _table(tmp_path / "t", tight)])
    assert conv["rtol_tight"] == 1e-8 and [c["rtol"] for c in conv["comparisons"]] == [1e-6]
    st = conv["comparisons"][0]["cells"][0]["steps"]["pick"]
    assert (st["same"], st["differ_phases_rad"]) == (3, [1.5])


def test_a_table_swept_over_the_tolerance_gives_one_cell_per_rtol(tmp_path):
    rows = ([_row(0.0, 20.0, p, "picked", 1e-6) for p in PHASES]
            + [_row(0.0, 20.0, p, "dropped", 1e-8) for p in PHASES])
    cs, _ = cells(_table(tmp_path / "s", rows))
    assert [(c["rtol"], c["n"], c["steps"]["pick"]["counts"]) for c in cs] == [
        (1e-8, 4, {"dropped": 4}), (1e-6, 4, {"picked": 4})]


EPS = 1e-12  # rad: a perturbation table's offset


def _perturbed(phases_outcomes, rtol, volts=20.0):
    """Rows of members each at phase - EPS, phase, phase + EPS with the given outcomes (None:
    a run that failed before the step)."""
    rows = []
    for ph, outs in phases_outcomes:
        for d, o in zip((-EPS, 0.0, EPS), outs, strict=True):
            r = _row(0.0, volts, ph + d, o, rtol)
            if o is None:
                r["status"] = "error"
            rows.append(r)
    return rows


def test_perturbation_groups_a_members_offsets_and_says_whether_they_agree(tmp_path):
    ensemble = [2 * math.pi * (k + 0.5) / 8 for k in range(8)]  # a cell's members
    rows = (_perturbed([(ph, ["picked"] * 3) for ph in ensemble[:2]]
                       + [(ensemble[2], ["picked", "dropped", "picked"]),
                          (ensemble[3], ["picked", None, "dropped"])], 1e-8)
            + _perturbed([(ensemble[2], ["dropped"] * 3)], 1e-6)
            + [_row(0.0, 20.0, ensemble[4], "picked", 1e-8)])   # one run: no verdict
    pert = perturbation(_table(tmp_path / "p", rows))
    got = [(m["rtol"], round(m["phase_rad"], 12), len(m["offsets_rad"]), m["failed_runs"],
            m["steps"]["pick"]["outcomes"], m["steps"]["pick"]["robust"])
           for m in pert["members"]]
    e = [round(ph, 12) for ph in ensemble]
    assert got == [(1e-8, e[0], 3, 0, ["picked"] * 3, True),
                   (1e-8, e[1], 3, 0, ["picked"] * 3, True),
                   (1e-8, e[2], 3, 0, ["picked", "dropped", "picked"], False),
                   (1e-8, e[3], 3, 1, ["picked", "dropped"], False),  # the failed run left out
                   (1e-8, e[4], 1, 0, ["picked"], None),
                   (1e-6, e[2], 3, 0, ["dropped"] * 3, True)]
    assert pert["members"][2]["offsets_rad"] == pytest.approx([-EPS, 0.0, EPS], abs=1e-15)


def test_phases_closer_than_the_threshold_each_are_not_chained_into_one_member(tmp_path):
    step = 0.6 * SAME_MEMBER_RAD
    rows = [_row(0.0, 20.0, 1.0 + k * step, "picked", 1e-8) for k in range(5)]
    pert = perturbation(_table(tmp_path / "p", rows))
    spans = [max(m["offsets_rad"]) - min(m["offsets_rad"]) for m in pert["members"]]
    assert len(pert["members"]) == 3 and max(spans) <= SAME_MEMBER_RAD
    # Two offsets without the unperturbed run: the member's phase is their mean.
    pert = perturbation(_table(tmp_path / "q", [_row(0.0, 20.0, 1.0 + d, "picked", 1e-8)
                                               for d in (-1e-7, 1e-7)]))
    (m,) = pert["members"]
    assert m["phase_rad"] == pytest.approx(1.0, abs=1e-15)
    assert m["offsets_rad"] == pytest.approx([-1e-7, 1e-7], abs=1e-15)


def test_a_perturbation_table_that_cannot_answer_is_refused(tmp_path):
    no_step = [{k: v for k, v in r.items() if k != "step_pick"}
               for r in _perturbed([(1.0, ["picked"] * 3)], 1e-8)]
    with pytest.raises(ValueError, match="no column 'step_pick'"):
        perturbation(_table(tmp_path / "a", no_step))
    other = _table(tmp_path / "b", _perturbed([(1.0, ["picked"] * 3)], 1e-8), sha="6" * 64)
    with pytest.raises(ValueError, match="another version of the scene"):
        perturbation(other, SHA)
    assert perturbation((other, ["pick"]), SHA)["steps"] == ["pick"]


def test_each_differing_member_is_marked_by_the_perturbation_tables_verdict(tmp_path, capsys):
    # 1.5 rad differs and flips under the offsets at 1e-8 (†); 2.5 differs and is robust (‡);
    # 3.5 differs and is perturbed only at the loose rtol (°); 0.5 agrees (no mark).
    conv = _table(tmp_path / "c", [
        _row(0.0, 20.0, p, o, r) for r, outs in
        ((1e-6, ["picked", "dropped", "dropped", "dropped"]), (1e-8, ["picked"] * 4))
        for p, o in zip(PHASES, outs, strict=True)])
    pert = _table(tmp_path / "p", _perturbed(
        [(0.5, ["picked"] * 3), (1.5, ["dropped", "picked", "picked"]),
         (2.5, ["picked"] * 3)], 1e-8) + _perturbed([(3.5, ["dropped"] * 3)], 1e-6))
    out = tmp_path / "out"
    assert main(["pick-and-place", str(conv), "--convergence", str(conv),
                 "--perturbation", str(pert), "--out", str(out)]) == 0
    md = (out / "pick_and_place.md").read_text()
    assert "| 1e-06 | 0, 0 | 20 | pick | 1/4 (differ: 1.50†, 2.50‡, 3.50°) |" in md
    assert ("| 1e-08 | 0, 0 | 20 | 1.500000 | -1.0e-12, 0, +1.0e-12 | 0 | pick | dropped, "
            "picked, picked | NO |") in md
    assert "offsets up to 1.0e-12 rad" in md
    assert "| 0, 0 | 20 | 1e-08 | 4 |" in md and "| 0, 0 | 20 | 1e-06 | 4 |" in md  # per rtol
    assert "not independent" not in md
    data = json.loads((out / "pick_and_place.json").read_text())
    assert [m["steps"]["pick"]["robust"] for m in data["perturbation"]["members"]] == [
        True, False, True, True]
    # The perturbation table as the success table: its offset runs are not members.
    assert main(["pick-and-place", str(pert), "--perturbation", str(pert),
                 "--out", str(tmp_path / "o2")]) == 0
    assert "not independent" in (tmp_path / "o2" / "pick_and_place.md").read_text()
    assert main(["pick-and-place", str(conv), "--perturbation", str(tmp_path / "no.parquet"),
                 "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert "--perturbation" in err and "pick_and_place_roundoff.toml" in err
