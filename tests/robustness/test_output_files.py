"""No tool writes over a file it did not create in this run, or through a symlink (issue 26,
"Bags destroyed, exit 0" and "Other outputs"): run's PNG and rerun file, plot's and
sweep-plot's PNGs, a sweep's files; a write that fails (full disk: simulated with
RLIMIT_FSIZE in a subprocess, or a monkeypatched write) is one `error:` line naming the file
and a non-zero exit."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from micro_osc_sim import files
from micro_osc_sim.cli import main
from micro_osc_sim.errors import InputError, OutputError

RUN = ["run", "free_beam", "--duration", "0.0005"]
REPO = Path(__file__).resolve().parents[2]


def _one_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, err
    assert "internal error" not in err and "Traceback" not in err, err
    return lines[0]


# ------------------------------------------------------------------ files.py itself
def test_write_new_refuses_existing_and_symlink(tmp_path):
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"precious")
    link = tmp_path / "out.png"
    link.symlink_to(victim)
    with pytest.raises(InputError, match="exists \\(a symlink\\)"):
        files.write_bytes_new(link, b"png")
    files.write_bytes_new(link, b"png", force=True)  # replaces the link, not its target
    assert victim.read_bytes() == b"precious"
    assert not link.is_symlink() and link.read_bytes() == b"png"
    with pytest.raises(InputError, match="exists"):
        files.write_bytes_new(victim, b"x")
    assert victim.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "victim.mcap"]


def test_write_failure_names_the_file_and_leaves_nothing(tmp_path):
    def fail(f):
        raise OSError(28, "No space left on device")
    target = tmp_path / "fig.png"
    with pytest.raises(OutputError, match=f"cannot write {target}: No space left on device"):
        files.write_new(target, fail)
    assert list(tmp_path.iterdir()) == []


def test_staged_outputs_abort_leaves_the_old_ones(tmp_path):
    old = tmp_path / "findings.json"
    old.write_text("old")
    with pytest.raises(KeyboardInterrupt), files.Staged() as st:
        st.tmp(old).write_text("new")
        raise KeyboardInterrupt
    assert old.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == [old.name]
    with files.Staged() as st:
        st.tmp(old).write_text("new")
    assert old.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == [old.name]


# ------------------------------------------------------------------ run
def test_run_out_png_is_refused_before_anything(tmp_path, capsys):
    """Was: the bag renamed to x.png, then the PNG written over it, exit 0."""
    out = tmp_path / "x.png"
    assert main([*RUN, "--out", str(out)]) == 2
    assert "same name" in _one_error(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_run_png_symlink_is_never_followed(tmp_path, capsys):
    """Was: a symlink at <out>.png made the PNG overwrite the bag it points to."""
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"a bag")
    (tmp_path / "y.png").symlink_to(victim)
    assert main([*RUN, "--out", str(tmp_path / "y.mcap")]) == 2
    assert "y.png exists (a symlink)" in _one_error(capsys.readouterr().err)
    assert victim.read_bytes() == b"a bag" and not (tmp_path / "y.mcap").exists()
    assert main([*RUN, "--out", str(tmp_path / "y.mcap"), "--force"]) == 0
    assert victim.read_bytes() == b"a bag"
    assert not (tmp_path / "y.png").is_symlink() and (tmp_path / "y.png").stat().st_size > 1000


def test_second_run_onto_same_out_keeps_the_first_png(tmp_path, capsys):
    out = tmp_path / "a.mcap"
    assert main([*RUN, "--out", str(out)]) == 0
    png = out.with_suffix(".png").read_bytes()
    bag = out.read_bytes()
    assert main([*RUN, "--out", str(out)]) == 2
    assert out.with_suffix(".png").read_bytes() == png and out.read_bytes() == bag
    # Only the bag left (its PNG deleted): the PNG check still refuses before the run.
    out.with_suffix(".png").unlink()
    out.unlink()
    out.with_suffix(".png").write_bytes(b"mine")
    capsys.readouterr()
    assert main([*RUN, "--out", str(out)]) == 2
    assert "a.png exists" in _one_error(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("kind", ["file", "symlink"])
def test_run_rerun_save_onto_existing_is_refused(tmp_path, capsys, kind):
    """Was: `--rerun save:victim.mcap` replaced an existing bag, exit 0."""
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"a bag")
    target = victim
    if kind == "symlink":
        target = tmp_path / "view.rrd"
        target.symlink_to(victim)
    assert main([*RUN, "--out", str(tmp_path / "r.mcap"), "--rerun", f"save:{target}"]) == 2
    assert "refusing to overwrite" in _one_error(capsys.readouterr().err)
    assert victim.read_bytes() == b"a bag" and not (tmp_path / "r.mcap").exists()


def test_run_rerun_save_same_as_bag_is_refused(tmp_path, capsys):
    out = tmp_path / "r.mcap"
    assert main([*RUN, "--out", str(out), "--rerun", f"save:{out}"]) == 2
    assert "same file as the bag" in _one_error(capsys.readouterr().err)


def test_run_png_write_failure_exits_nonzero_naming_the_png(tmp_path, capsys, monkeypatch):
    from micro_osc_sim import run as run_mod

    def full(fig, path, force=False, flag="--force", own=False):
        raise OutputError(f"cannot write {path}: No space left on device [Errno 28]")
    monkeypatch.setattr(run_mod, "savefig", full)
    out = tmp_path / "b.mcap"
    assert main([*RUN, "--out", str(out)]) == 4
    line = _one_error(capsys.readouterr().err)
    assert str(out.with_suffix(".png")) in line and "No space left" in line
    assert out.is_file()  # the bag itself is finished


# ------------------------------------------------------------------ plot, sweep-plot
@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("bag")
    out = d / "b.mcap"
    assert main([*RUN, "--out", str(out)]) == 0
    return out


def test_plot_png_symlink_is_never_followed(bag, tmp_path, capsys):
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"a bag")
    (tmp_path / "b_fig9_laser.png").symlink_to(victim)
    assert main(["plot", str(bag), "--out", str(tmp_path)]) == 2
    assert "b_fig9_laser.png exists (a symlink)" in _one_error(capsys.readouterr().err)
    assert victim.read_bytes() == b"a bag"
    assert not (tmp_path / "b_fig11_sphere.png").exists()
    assert main(["plot", str(bag), "--out", str(tmp_path), "--force"]) == 0
    assert victim.read_bytes() == b"a bag"


def test_plot_write_failure_names_the_file(bag, tmp_path, capsys, monkeypatch):
    """Was: "No space left on device" without the file (matplotlib's own OSError)."""
    import matplotlib.figure

    def full(self, fname, *a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    assert main(["plot", str(bag), "--out", str(tmp_path)]) == 4
    line = _one_error(capsys.readouterr().err)
    assert str(tmp_path / "b_fig9_laser.png") in line and "No space left" in line
    assert list(tmp_path.iterdir()) == []


def _sweep_dir(tmp_path, axes=("drive.amplitude",)):
    spec = tmp_path / "s.toml"
    body = 'scene = "free_beam"\nduration = 0.0005\n'
    for a in axes:
        body += f'[[axis]]\nkey = "{a}"\nvalues = [1.0, 2.0]\n'
    spec.write_text(body)
    out = tmp_path / "sw"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0"]) == 0
    return spec, out


def test_sweep_plot_png_symlink_is_never_followed(tmp_path, capsys):
    _, out = _sweep_dir(tmp_path)
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"a bag")
    (out / "sweep_sw_curves.png").symlink_to(victim)
    assert main(["sweep-plot", str(out)]) == 2
    assert "exists (a symlink)" in _one_error(capsys.readouterr().err)
    assert victim.read_bytes() == b"a bag"
    assert main(["sweep-plot", str(out), "--force"]) == 0
    assert victim.read_bytes() == b"a bag"


@pytest.mark.parametrize("edit", [
    pytest.param(lambda m: {**m, "axes": {"a": 1}}, id="axes-a-table"),
    pytest.param(lambda m: {**m, "axes": ["no.such.key"]}, id="axis-not-in-table"),
    pytest.param(lambda m: [m], id="a-list-for-the-object"),
    pytest.param(lambda m: {**m, "spec": {**m["spec"], "plot": [1]}}, id="plot-a-list"),
    pytest.param(lambda m: {**m, "spec": {**m["spec"], "plot": {"reference": [
        {"metric": "x", "x": [1], "y": "a"}]}}}, id="reference-not-numbers"),
    pytest.param(lambda m: "[" * 100_000 + "]" * 100_000, id="deep-json"),
])
def test_sweep_plot_crafted_sweep_json_is_one_line(tmp_path, capsys, edit):
    _, out = _sweep_dir(tmp_path)
    meta = json.loads((out / "sweep.json").read_text())
    new = edit(meta)
    (out / "sweep.json").write_text(new if isinstance(new, str) else json.dumps(new))
    capsys.readouterr()
    assert main(["sweep-plot", str(out)]) == 2
    assert "damaged sweep output" in _one_error(capsys.readouterr().err)
    assert not list(out.glob("*.png"))


def test_sweep_into_another_specs_dir_is_refused(tmp_path, capsys):
    """Was: spec B's --out at spec A's folder exited 0 and mixed them."""
    _, out = _sweep_dir(tmp_path)
    before = (out / "sweep.json").read_text()
    other = tmp_path / "other.toml"
    other.write_text('scene = "free_beam"\nduration = 0.0005\n[[axis]]\nkey = "drive.frequency"'
                     '\nvalues = [3000.0]\n')
    capsys.readouterr()
    assert main(["sweep", str(other), "--out", str(out), "--workers", "0"]) == 2
    assert "holds the results of another sweep" in _one_error(capsys.readouterr().err)
    assert (out / "sweep.json").read_text() == before


def test_sweep_files_replace_a_planted_symlink_never_follow_it(tmp_path):
    spec, out = _sweep_dir(tmp_path)
    victim = tmp_path / "victim.mcap"
    victim.write_bytes(b"a bag")
    (out / "sweep.json").rename(tmp_path / "keep.json")
    (out / "sweep.json").symlink_to(tmp_path / "keep.json")
    (out / "results.parquet").unlink()
    (out / "results.parquet").symlink_to(victim)
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0"]) == 2  # refused
    (out / "sweep.json").unlink()
    (tmp_path / "keep.json").rename(out / "sweep.json")
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0"]) == 0
    assert victim.read_bytes() == b"a bag"
    assert not (out / "results.parquet").is_symlink()


_FSIZE_CHILD = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
from micro_osc_sim.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_sweep_on_a_full_disk_exits_nonzero_naming_the_file(tmp_path):
    """Was: a sweep whose folder is on a full disk exited 0. A file-size limit of 4 kB: the
    first file past it fails with EFBIG, named, at once."""
    spec = tmp_path / "s.toml"
    spec.write_text('scene = "free_beam"\nduration = 0.0005\n[[axis]]\nkey = '
                    '"drive.amplitude"\nvalues = [1.0, 2.0]\n')
    out = tmp_path / "sw"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    r = subprocess.run([sys.executable, "-c", _FSIZE_CHILD, "sweep", str(spec), "--out",
                        str(out), "--workers", "0", "--bags"], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 4, r.stderr
    line = _one_error(r.stderr)
    assert str(out) in line and ("too large" in line or "bag" in line), line


def test_sweep_bags_that_do_not_fit_exit_nonzero(tmp_path, capsys, monkeypatch):
    """A bag that cannot be written marks its point recording_error; the sweep exits 4."""
    from micro_osc_sim.record import recorder

    real_open = os.open

    def no_space(path, flags, *a, **k):
        if str(path).endswith(".mcap.partial"):
            raise OSError(28, "No space left on device", str(path))
        return real_open(path, flags, *a, **k)
    monkeypatch.setattr(recorder.os, "open", no_space)
    spec = tmp_path / "s.toml"
    spec.write_text('scene = "free_beam"\nduration = 0.0005\n[[axis]]\nkey = '
                    '"drive.amplitude"\nvalues = [1.0]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--workers", "0",
                 "--bags"]) == 4
    assert "could not be written" in _one_error(capsys.readouterr().err)


def test_run_rerun_save_is_published_when_complete(tmp_path):
    """The .rrd is written under a temporary name and renamed at the end: no leftovers."""
    rrd = tmp_path / "view.rrd"
    assert main([*RUN, "--out", str(tmp_path / "r.mcap"), "--rerun", f"save:{rrd}"]) == 0
    assert rrd.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap", "r.png", "view.rrd"]


def test_sweep_into_a_dir_of_another_version_of_its_builtin_scene_is_refused(tmp_path, capsys,
                                                                            monkeypatch):
    """A built-in's point ids carry only its name: a resume after the built-in's file changed
    would have kept the old rows as done. sweep.json records the base scene's text."""
    import hashlib

    import micro_osc_sim.sweep.driver as driver
    from micro_osc_sim.scene.load import load_scene

    _, out = _sweep_dir(tmp_path)
    meta = json.loads((out / "sweep.json").read_text())
    scene = load_scene("free_beam").model_dump(mode="python")
    assert meta["base_scene_sha256"] == hashlib.sha256(repr(scene).encode()).hexdigest()
    # A change of any value changes it (a comment does not: the scene as loaded is hashed).
    other = load_scene("free_beam", ["drive.amplitude=6.0"]).model_dump(mode="python")
    assert hashlib.sha256(repr(other).encode()).hexdigest() != meta["base_scene_sha256"]
    before = (out / "results.parquet").read_bytes()
    monkeypatch.setattr(driver, "base_scene_sha256", lambda spec: "0" * 64)
    capsys.readouterr()
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "0"]) == 2
    err = _one_error(capsys.readouterr().err)
    assert "holds the results of another sweep" in err and "free_beam has changed" in err
    assert (out / "results.parquet").read_bytes() == before
    # A directory written before the record existed is resumed as before.
    del meta["base_scene_sha256"]
    (out / "sweep.json").write_text(json.dumps(meta))
    monkeypatch.undo()
    for _ in range(2):  # and it is not blessed by the resume: the next one warns again
        capsys.readouterr()
        assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "0"]) == 0
        assert "records no base scene hash" in capsys.readouterr().out
        assert "base_scene_sha256" not in json.loads((out / "sweep.json").read_text())
