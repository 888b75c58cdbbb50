"""One name per meaning across commands (issue 26): --tension-rate is |dt/dt| <= R everywhere,
--control-rate the control loop; the old --rate keeps its old meaning in each command (a hidden
alias with a deprecation note). tot simulate --reference smooth works without a rate bound;
tot animate reuses the latest tot solve result; tot --help speaks to a user."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tot.cli import build_parser, main

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_smooth_tension_rate_and_its_old_name(capsys):
    args = build_parser("smooth").parse_args(["smooth", "--tension-rate", "100,200"])
    assert args.tension_rate == "100,200" and "deprecated" not in capsys.readouterr().err
    old = build_parser("smooth").parse_args(["smooth", "--rate", "300"])
    assert old.tension_rate == "300"
    assert capsys.readouterr().err.strip() == "tot smooth: --rate is deprecated, use --tension-rate (same meaning)"


def test_simulate_control_rate_and_its_old_name(capsys):
    args = build_parser("simulate").parse_args(["simulate", "--control-rate", "500", "--tension-rate", "50"])
    assert args.control_rate == 500.0 and args.tension_rate == 50.0
    old = build_parser("simulate").parse_args(["simulate", "--rate", "250"])
    assert old.control_rate == 250.0 and old.tension_rate is None  # the old meaning in this command
    assert "--rate is deprecated, use --control-rate" in capsys.readouterr().err
    assert build_parser("simulate").parse_args(["simulate"]).control_rate == 1000.0


@pytest.mark.parametrize("cmd", ["smooth", "simulate"])
def test_old_rate_flag_hidden_from_help(cmd, capsys):
    with pytest.raises(SystemExit):
        build_parser(cmd).parse_args([cmd, "--help"])
    out = capsys.readouterr().out
    assert "--rate " not in out and "--tension-rate" in out
    assert ("--control-rate" in out) == (cmd == "simulate")


def test_bad_control_rate_names_the_new_flag(capsys):
    assert main(["simulate", "--control-rate", "-1"]) == 2
    assert "--control-rate" in capsys.readouterr().err


def test_simulate_smooth_reference_out_of_the_box(tmp_path, capsys):
    """No --tension-rate and no limits in the spec: the documented default 10 f_y per second, printed."""
    js = tmp_path / "s.json"
    rc = main(["simulate", str(PROBLEMS / "fig2_system1.yaml"), "--reference", "smooth", "--controller", "open-loop",
               "--no-plots", "--out", str(tmp_path / "o"), "--json", str(js)])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "the default 10 f_y per second" in err and "N/s" in err
    assert json.loads(js.read_text())["max_tracking_error"] >= 0


def test_animate_reuses_the_latest_result(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "--solver", "reachability", "--grid", "60", "--no-plots", "-q"]) == 0
    capsys.readouterr()
    assert main(["animate", "--frames", "3", "--fps", "10"]) == 0
    out = capsys.readouterr().out
    assert "using reachability's result in tot_out/two_link_pulley/" in out and "solving" not in out
    summary = json.loads((tmp_path / "tot_out" / "two_link_pulley" / "summary.json").read_text())
    T = summary["results"][0]["duration"]
    # what each number is: the motion's T, frames at fps, the loop's length, the time it took
    assert f"the motion takes T = {T:.4g} s; 3 frames at 10 fps (a 0.8 s loop" in out and "made in" in out
    assert (tmp_path / "tot_out" / "two_link_pulley" / "animation.gif").stat().st_size > 1000


def test_animate_solves_a_spec_without_a_result(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["animate", str(PROBLEMS / "fig2_system1.yaml"), "--solver", "reachability", "--frames", "2"]) == 0
    out = capsys.readouterr().out
    assert "solving fig2_system1 with reachability (N = 200): tot_out/fig2_system1 holds no" in out


def test_top_level_help_is_a_user_sentence(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "tot.commands" not in out and "``" not in out
    assert "tendon-driven robots" in out and "tot solve" in out
