"""``tot saturation`` end to end: CSV content against closed forms, PNGs written, exit codes."""
import csv
from pathlib import Path

import numpy as np
import pytest
import yaml

from tot.cli import main

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_fig3_from_fig2_specs(tmp_path, capsys):
    rc = main(["saturation", str(PROBLEMS / "fig2_system1.yaml"), str(PROBLEMS / "fig2_system2.yaml"),
               "--out", str(tmp_path), "--points", "41"])
    assert rc == 0
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
    header, d1 = read_csv(tmp_path / "fig2_system1" / "saturation.csv")
    assert header == ["tau_over_fy", "theta_deg", "S_inf", "S_2"]
    assert d1.shape == (171 * 41, 4)
    # system 1: S = |tau| / (r f_y) for both allocations (G_1 t_d = 0), r = 0.1
    np.testing.assert_allclose(d1[:, 2], np.abs(d1[:, 0]) / 0.1, atol=1e-9)
    np.testing.assert_allclose(d1[:, 3], np.abs(d1[:, 0]) / 0.1, atol=1e-9)
    _, d2 = read_csv(tmp_path / "fig2_system2" / "saturation.csv")
    assert np.all(d2[:, 2] <= d2[:, 3] + 1e-12)            # min-max never worse (Fig. 3b vs 3c)
    band = (d2[:, 1] >= 30) & (d2[:, 1] <= 150)
    ok1 = d1[band, 2] <= 1
    assert np.all(d2[band, 2][ok1] <= 1)                   # system 2 carries what system 1 carries
    assert np.sum(d2[band, 2] <= 1) > 1.5 * np.sum(ok1)    # and more
    out = capsys.readouterr().out
    assert "fig2_system1" in out and "sustains" in out and "fig3.png" in out


def test_one_spec_default_files(tmp_path):
    rc = main(["saturation", str(PROBLEMS / "fig2_system2.yaml"), "--out", str(tmp_path),
               "--points", "21", "--theta", "0,180"])
    assert rc == 0
    assert (tmp_path / "saturation.png").exists()
    _, d = read_csv(tmp_path / "saturation.csv")
    at0 = d[:, 1] == 0                                     # G_2 = 0 at theta = 0: no solution
    assert np.all(np.isinf(d[at0 & (d[:, 0] != 0), 2])) and np.all(d[at0 & (d[:, 0] == 0), 2] == 0)
    # theta = 180 deg: G_2 is ~1e-17 (sin(pi) in floating point), so S is inf or far above 1
    assert np.all(d[(d[:, 1] == 180) & (d[:, 0] != 0), 2] > 1e6)


def test_multi_dof_without_path(tmp_path, capsys):
    data = yaml.safe_load((PROBLEMS / "plant1.yaml").read_text())
    data.pop("path")
    spec = tmp_path / "plant1_no_path.yaml"
    spec.write_text(yaml.safe_dump(data))
    rc = main(["saturation", str(spec), "--out", str(tmp_path / "o"), "--points", "15"])
    assert rc == 0  # (--out: not tmp_path itself, which holds the user's spec: tot refuses it, issue 30)
    header, _ = read_csv_text(tmp_path / "o" / "saturation_q0.csv")
    assert header == ["direction", "tau", "S_inf", "S_2"]
    assert (tmp_path / "o" / "saturation_q0.png").exists()
    assert "no path" in capsys.readouterr().out


def read_csv_text(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_bad_input_exit_2(tmp_path, capsys):
    assert main(["saturation", str(tmp_path / "missing.yaml")]) == 2
    assert main(["saturation", str(PROBLEMS / "fig2_system1.yaml"), "--theta", "90,10",
                 "--out", str(tmp_path)]) == 2
    assert "--theta" in capsys.readouterr().err
