"""One validation for every entry point (issue 15, item 1): every numeric flag of every
subcommand is checked like a scene value, before anything runs: one line on stderr naming the
flag, the value and the rule, exit status 2, never a traceback. Scenes take no bool or string
for a number; scripted commands that cannot act are reported at load. A hypothesis fuzz over
the flags asserts the same for arbitrary values."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from micro_osc_sim import limits
from micro_osc_sim.cli import main
from micro_osc_sim.errors import InputError


def _run_cli(capsys, argv):
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse's own mistakes (not a number, bad choice)
        rc = e.code
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _assert_one_clean_line(rc, err, *fragments):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc not in (0, None), err
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(lines) == 1, lines
    assert "error:" in lines[0], lines
    for f in fragments:
        assert f in lines[0], (f, lines[0])


# (argv, fragments of the one error line). Every numeric flag of every subcommand.
BAD_FLAGS = [
    (["run", "free_beam", "--duration", "nan"], ["--duration", "nan", "finite"]),
    (["run", "free_beam", "--duration", "inf"], ["--duration", "finite"]),
    (["run", "free_beam", "--duration", "1e9"], ["--duration", "1000000000.0", "limit 10000 s"]),
    (["run", "free_beam", "--duration", "0"], ["--duration", "must be > 0 s"]),
    (["run", "free_beam", "--duration", "-1"], ["--duration", "-1.0", "> 0"]),
    (["run", "free_beam", "--duration", "1e-12"], ["--duration", "one laser sample period"]),
    (["run", "free_beam", "--duration", "abc"], ["--duration", "invalid float"]),
    (["run", "free_beam", "--samples-per-message", "0"], ["--samples-per-message", ">= 1"]),
    (["run", "free_beam", "--samples-per-message", "-5"], ["--samples-per-message", "-5"]),
    (["run", "free_beam", "--samples-per-message", "1000000000"],
     ["--samples-per-message", "limit 100000"]),
    (["run", "free_beam", "--object-state-rate", "0"], ["--object-state-rate", "> 0 Hz"]),
    (["run", "free_beam", "--object-state-rate", "nan"], ["--object-state-rate", "finite"]),
    (["run", "free_beam", "--object-state-rate", "-1000"], ["--object-state-rate", "-1000"]),
    (["run", "free_beam", "--object-state-rate", "1e12"],
     ["--object-state-rate", "laser.sample_rate = 100000 Hz"]),
    (["run", "free_beam", "--flush-interval", "-1"], ["--flush-interval", ">= 0 s"]),
    (["run", "free_beam", "--flush-interval", "nan"], ["--flush-interval", "finite"]),
    (["run", "free_beam", "--flush-interval", "1e9"], ["--flush-interval", "limit 3600 s"]),
    (["run", "free_beam", "--rerun", "bogus"], ["--rerun", "bogus", "save:PATH.rrd"]),
    (["run", "free_beam", "--flush-clock", "moon"], ["--flush-clock", "moon"]),
    (["run", "free_beam", "--no-record", "--out", "x.mcap"], ["--no-record", "--out"]),
    (["run", "free_beam", "--no-record", "--force"], ["--no-record", "--force"]),
    (["paper", "--ensemble", "1"], ["--ensemble", "2"]),
    (["paper", "--ensemble", "nan"], ["--ensemble"]),
    (["paper", "--workers", "-1"], ["--workers", "0"]),
    (["release", "--ensemble", "0"], ["--ensemble", "2"]),
    (["release", "--map", "missing.parquet"], ["--map", "missing.parquet"]),
    (["play", "x.mcap", "--rate", "0"], ["--rate", "> 0"]),
    (["play", "x.mcap", "--rate", "nan"], ["--rate", "finite"]),
    (["play", "x.mcap", "--rate", "1e30"], ["--rate", "limit"]),
    (["play", "x.mcap", "--delay", "-1"], ["--delay", ">= 0 s"]),
    (["resim", "x.mcap", "--atol", "-1"], ["--atol", ">= 0"]),
    (["resim", "x.mcap", "--rtol", "nan"], ["--rtol", "finite"]),
    (["sweep", "x.toml", "--workers", "-3"], ["--workers", "-3", ">= 0"]),
    (["sweep", "x.toml", "--workers", "100000"], ["--workers", "limit 256"]),
    (["send", "drive", "--amplitude", "nan", "--frequency", "1"], ["--amplitude", "finite"]),
    (["send", "drive", "--amplitude", "1", "--frequency", "inf"], ["--frequency", "finite"]),
    (["send", "drive", "--amplitude", "1", "--frequency", "1", "--timeout", "0"],
     ["--timeout", "> 0 s"]),
    (["send", "approach", "--x", "nan"], ["--x", "finite"]),
    (["send", "approach", "--speed", "nan"], ["--speed", "finite"]),
    (["bench", "rtf", "--cap", "-1"], ["--cap", "> 0 s"]),
    (["modes", "free_beam", "--set", "duration=true"], ["duration = True", "not a bool"]),
    (["run", "free_beam", "--set", 'duration="0.01"'], ["duration = '0.01'", "not a string"]),
    (["run", "free_beam", "--set", "sphere.present=1"], ["sphere.present = 1", "true or false"]),
    (["modes", "free_beam", "--set", "beam.length=nan"], ["beam.length", "nan"]),
    (["node", "--set", "duration=true"], ["duration = True", "not a bool"]),
]


@pytest.mark.parametrize("argv,fragments", BAD_FLAGS, ids=[" ".join(a) for a, _ in BAD_FLAGS])
def test_bad_flag_is_one_line_and_non_zero(capsys, tmp_path, monkeypatch, argv, fragments):
    monkeypatch.chdir(tmp_path)  # sweep/play/resim paths do not exist: flags are checked first
    (tmp_path / "x.toml").write_text('scene = "free_beam"\n[[axis]]\nkey = "drive.amplitude"\n'
                                     'values = [1.0]\n')
    rc, _, err = _run_cli(capsys, argv)
    _assert_one_clean_line(rc, err, *fragments)


def test_default_object_state_rate_follows_a_slow_laser():
    # laser.sample_rate = 1 Hz: the default 1000 Hz is lowered to it, not an error.
    assert limits.check_object_state_rate("--object-state-rate", None, 1.0, 1000.0) == 1.0
    assert limits.check_object_state_rate("--object-state-rate", None, 1e5, 1000.0) == 1000.0
    with pytest.raises(InputError, match="exceeds laser.sample_rate = 1 Hz"):
        limits.check_object_state_rate("--object-state-rate", 2.0, 1.0, 1000.0)


def test_slow_laser_runs_with_the_default_rate(capsys, tmp_path):
    out = tmp_path / "slow.mcap"
    rc, text, err = _run_cli(capsys, ["run", "free_beam", "--set", "laser.sample_rate=500",
                                      "--duration", "0.01", "--out", str(out)])
    assert rc == 0, err
    from micro_osc_sim.record.reader import read_bag

    b = read_bag(out)
    assert b.info["object_state_rate_hz"] == "500.0"
    assert len(b.topic("/stage/state")) == 6  # t = 0, 2, ..., 10 ms


def test_scripted_commands_that_cannot_act_are_reported_at_load(capsys, tmp_path):
    cmds = ("commands=[{t=0.0005, approach={x=1.0, max_speed=inf}}, "
            "{t=5.0, drive={amplitude=6.0, frequency=3598.0}}]")
    rc, _, err = _run_cli(capsys, ["run", "free_beam", "--duration", "0.001", "--set", cmds,
                                   "--out", str(tmp_path / "w.mcap")])
    assert rc == 0
    warn = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert len(warn) == 2, err
    assert "commands[0].approach" in warn[0] and "x = 1 m outside [-0.05, 0.05] m" in warn[0]
    assert "commands[1] at t = 5 s is after the end of the run (0.001 s)" in warn[1]


def test_check_number_rules():
    assert limits.check_number("--n", 3.0, integer=True, ge=1) == 3
    for bad, match in ((True, "not bool"), ("1", "not str"), (None, "not NoneType"),
                       (2.5, "whole number")):
        with pytest.raises(InputError, match=match):
            limits.check_number("--n", bad, integer=True)
    assert limits.check_number("--speed", math.inf, allow_inf=True) == math.inf


# ---------------------------------------------------------------- fuzz over the flags
_VALUES = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "0", "-0", "-1", "1e-300", "1e300", "", "abc",
                     "0x10", "1_000", " 5", "1e", "--", "true", "None", "\x00"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-10**12, max_value=10**12).map(str),
)
_FLAGS = [("run", "--duration"), ("run", "--samples-per-message"),
          ("run", "--object-state-rate"), ("run", "--flush-interval"), ("run", "--rerun"),
          ("paper", "--ensemble"), ("paper", "--workers"), ("release", "--ensemble"),
          ("play", "--rate"),
          ("play", "--delay"), ("resim", "--atol"), ("resim", "--rtol"),
          ("sweep", "--workers"), ("bench", "--cap")]
_POSITIONAL = {"run": ["free_beam"], "play": ["missing.mcap"], "resim": ["missing.mcap"],
               "sweep": ["missing.toml"], "bench": ["rtf"], "paper": [], "release": []}


@settings(max_examples=120, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flag=st.sampled_from(_FLAGS), value=_VALUES)
def test_fuzz_flags_never_traceback(capsys, tmp_path_factory, monkeypatch, flag, value):
    """Any value of any numeric flag: rejected with one clean line, or (a valid value) the
    command gets past every check to the point where the work would start, which is stubbed
    here to fail with one line ('stopped') — never a traceback."""
    cmd, name = flag
    monkeypatch.chdir(tmp_path_factory.mktemp("fuzz"))

    def stop(*a, **k):
        raise InputError("stopped")

    # Where each command's work starts, after all of its checks.
    monkeypatch.setattr("micro_osc_sim.warmup.compile_all", stop)
    monkeypatch.setattr("micro_osc_sim.analysis.paper.paper_report", stop)
    monkeypatch.setattr("micro_osc_sim.analysis.release.release_report", stop)
    monkeypatch.setattr("micro_osc_sim.bench.rtf.main", stop)
    rc, _, err = _run_cli(capsys, [cmd, *_POSITIONAL[cmd], f"{name}={value}"])
    _assert_one_clean_line(rc, err)
