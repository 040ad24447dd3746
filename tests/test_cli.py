"""The command line, run as a user runs it (in-process through main())."""

import json

from micro_osc_sim.cli import main


def test_modes_json(capsys):
    assert main(["modes", "paper_5v", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    for key in ("omega_rad_s", "frequency_hz", "damping_ratio"):
        vals = rep[key]
        assert vals == sorted(vals) and len(vals) >= 6
    assert abs(rep["omega_rad_s"][3] - 22607) < 2
    assert abs(rep["k_mv"] - 2.80e-5) / 2.80e-5 < 0.01


def test_modes_text_with_override(capsys):
    assert main(["modes", "free_beam", "--set", "model.n_modes=4"]) == 0
    out = capsys.readouterr().out
    assert "4 retained modes" in out and "k_mv" in out


def test_run_free_beam_writes_outputs(tmp_path, capsys):
    from micro_osc_sim.record.reader import read_bag

    out = tmp_path / "fb.mcap"
    assert main(["run", "free_beam", "--duration", "0.002", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for word in ("scene", "simulated time", "wall time", "real-time factor"):
        assert word in text
    bag = read_bag(out)
    n = sum(len(m.msg.displacement) for m in bag.topic("/laser/displacement"))
    assert bag.finished and n == 201 and out.with_suffix(".png").stat().st_size > 1000
    assert not out.with_suffix(".npz").exists()


def test_run_no_record_writes_nothing_and_prints_the_timings(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "free_beam", "--duration", "0.002", "--no-record"]) == 0
    text = capsys.readouterr().out
    for line in ("wall time", "real-time factor", "recording       off (--no-record",
                 "wrote           nothing (--no-record)"):
        assert line in text
    assert not any(tmp_path.rglob("*.mcap*")) and not any(tmp_path.rglob("*.png"))


def test_recorded_run_prints_what_recording_cost(tmp_path, capsys):
    assert main(["run", "free_beam", "--duration", "0.002", "--out",
                 str(tmp_path / "fb.mcap")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("recording"))
    assert "s of the wall time" in line and "open" in line and "close" in line


def test_bad_scene_is_one_clear_error(capsys):
    assert main(["modes", "paper_5v", "--set", "sphere.radius=-1"]) == 2
    err = capsys.readouterr().err
    assert "sphere.radius = -1 m" in err and "Traceback" not in err
