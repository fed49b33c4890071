"""The command line in-process: the output contract, figures that are not blank, bad input."""
import csv
import json

import matplotlib.image as mpimg
import numpy as np
import pytest

from taichi_mpm.cli import main

SHORT = ["--set", "t_end=0.2", "--set", "frame_interval=0.1"]


def _not_blank(path, coloured=0.01):
    """At least a fraction ``coloured`` of the pixels are saturated colours (maps, lines),
    not white background or grey text."""
    img = mpimg.imread(path)[..., :3]
    assert img.shape[0] > 100 and img.shape[1] > 100
    spread = img.max(axis=2) - img.min(axis=2)
    assert (spread > 0.3).mean() > coloured, path


def test_run_writes_the_contract(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "cantilever-plastic", "--scheme", "selective", "--out", str(out),
                 "-q"] + SHORT) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "scheme", "parameters", "dt", "steps", "t_end", "stress_extremes",
                "tip_deflection", "energy", "wall_time_s", "startup_s", "taichi_version", "arch"):
        assert key in summary
    assert summary["status"] == "ok" and summary["scheme"] == "selective"
    assert summary["parameters"]["yield_stress"] == 4000.0
    assert summary["t_end"] == pytest.approx(0.2)
    assert summary["steps"] * summary["dt"] == pytest.approx(0.2)
    assert set(summary["stress_extremes"]) == {"sxx", "syy", "szz", "sxy", "mises"}
    assert set(summary["energy"]) >= {"kinetic", "strain", "gravity_work", "plastic_dissipation",
                                      "balance_error"}
    with open(out / "history.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "tip_deflection", "kinetic", "strain", "gravity_work",
                       "plastic_dissipation", "damping_dissipation"]
    assert len(rows) == 1 + 21  # t = 0, 0.01, ..., 0.2
    pts = np.load(out / "points_final.npz")
    assert pts["x0"].shape == (256, 2) and pts["stress"].shape == (256, 4)
    for key in ("x", "v", "mass", "volume"):
        assert key in pts
    assert np.isclose(pts["mass"].sum(), 10.0 * 8.0 * 2.0)
    frames = sorted((out / "frames").glob("*.png"))
    assert len(frames) == 3 * 3  # sxx, sxy, mises at t = 0, 0.1, 0.2
    _not_blank(frames[-1], coloured=0.05)


def test_compare_writes_figures(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "cantilever-elastic", "--schemes", "standard,selective",
                 "--out", str(out), "--no-frames", "-q"] + SHORT) == 0
    _not_blank(out / "comparison.png", coloured=0.05)
    for name in ("energy.png", "tip.png"):  # line plots: a few per cent of coloured pixels
        _not_blank(out / name, coloured=0.001)
    data = json.loads((out / "comparison.json").read_text())
    assert set(data["summaries"]) == {"standard", "selective"}
    for scheme in ("standard", "selective"):
        assert (out / scheme / "summary.json").exists()
        assert not (out / scheme / "frames").exists()


def test_existing_output_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "precious.txt").write_text("data")
    assert main(["run", "cantilever-elastic", "--out", str(out)] + SHORT) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "precious.txt").read_text() == "data"


def test_list_names_scenarios_schemes_and_parameters(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for word in ("cantilever-elastic", "cantilever-plastic", "selective-consistent",
                 "youngs_modulus", "points_per_cell", "output_interval", "plane"):
        assert word in text
