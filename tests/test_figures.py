"""Figures of runs and comparisons (issue 21, items 2, 4 and 9): a failed method is marked
as failed, with its time, on every figure and in summary.md; the multi-method figures lay
out any number of methods without a warning; the frames of a compare share one colour range;
colour bars are no taller than their plots; tick labels are formatted; diagnostics.md has a
title, the problem and definitions."""
import json
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import taichi_mpm.io.render as render
from taichi_mpm.app.session import RunResult, draw_comparison, run_case
from taichi_mpm.config import with_overrides
from taichi_mpm.method import parse_method
from taichi_mpm.problems.registry import get_scenario

LABELS8 = ["standard", "selective", "gimp", "bspline2", "usl", "gimp+selective-consistent",
           "bspline2+usl+pic", "bspline3+apic+bbar"]


def _history(k: int, n: int = 40) -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 1.0 - 0.05 * k, n)
    return {"t": t, "tip_deflection": -0.01 * (1 + k) * np.sin(3 * t) ** 2,
            "kinetic": 100 * (1 + k) * np.sin(5 * t) ** 2, "strain": 80.0 * t,
            "gravity_work": 180.0 * t, "plastic_dissipation": np.zeros(n),
            "damping_dissipation": np.zeros(n)}


def _snap(t: float, scale: float) -> SimpleNamespace:
    x = np.stack(np.meshgrid(np.arange(16) * 0.5 + 0.25, np.arange(4) * 0.5 + 0.25), -1).reshape(-1, 2)
    stress = np.zeros((len(x), 4))
    stress[:, 0] = scale * 8.0e5 * (x[:, 1] - 1.0)
    stress[:, 3] = -scale * 2.0e5 * x[:, 0] / 8.0
    return SimpleNamespace(t=t, x=x, stress=stress)


@pytest.fixture
def captured(monkeypatch):
    """Every figure saved by render, kept open: {file name: figure}."""
    figures = {}

    def keep(fig, path):
        figures[Path(path).name] = fig
        fig.canvas.draw()

    monkeypatch.setattr(render, "save_figure", keep)
    yield figures
    for fig in figures.values():
        render.plt.close(fig)


def _texts(fig) -> str:
    """Every piece of text a figure shows (titles, labels, legends, annotations)."""
    out = [t.get_text() for t in fig.findobj(render.matplotlib.text.Text)]
    return "\n".join(out)


@pytest.mark.parametrize("n", [pytest.param(6, marks=pytest.mark.slow), 8])
def test_multi_method_figures_lay_out_any_number_of_methods(tmp_path, captured, n):
    labels = LABELS8[:n]
    histories = {label: _history(k) for k, label in enumerate(labels)}
    notes = {labels[2]: "FAILED at t = 0.9 s"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no matplotlib warning reaches the terminal
        render.energy_figure(histories, tmp_path / "energy.png", "demo", notes=notes)
        render.tip_figure(histories, tmp_path / "tip.png", "demo", notes=notes)
        render.comparison_figure({label: _snap(1.0, 1.0) for label in labels},
                                 tmp_path / "comparison.png", "demo", 0.5, notes=notes)
    for name in ("energy.png", "tip.png"):
        fig = captured[name]
        data_axes = [a for a in fig.axes if a.axison]
        legend_axes = [a for a in fig.axes if not a.axison]
        assert len(legend_axes) == 1 and legend_axes[0].get_legend() is not None
        renderer = fig.canvas.get_renderer()
        for ax in data_axes:  # no legend on (or overlapping) the data panels
            assert ax.get_legend() is None
            box = ax.get_window_extent(renderer)
            for legend in legend_axes[0].findobj(render.matplotlib.legend.Legend):
                assert not box.overlaps(legend.get_window_extent(renderer)), name
        # every method's line distinct in (colour, style): no two share one solid black line
        lines = [ln for ln in data_axes[-1].get_lines() if len(ln.get_xdata()) > 1]
        styles = {(tuple(np.round(render.matplotlib.colors.to_rgba(ln.get_color()), 3)),
                   str(ln.get_linestyle())) for ln in lines}
        assert len(styles) == n, name
        entries = [t.get_text() for lg in legend_axes[0].findobj(render.matplotlib.legend.Legend)
                   for t in lg.get_texts()]
        assert all(any(e.startswith(label) for e in entries) for label in labels), name
        # the legend stays inside the figure
        fig_box = fig.bbox
        for legend in legend_axes[0].findobj(render.matplotlib.legend.Legend):
            lb = legend.get_window_extent(renderer)
            assert lb.x1 <= fig_box.x1 + 1 and lb.y0 >= fig_box.y0 - 1, name
        assert "FAILED at t = 0.9 s" in _texts(fig)


def test_panels_show_the_time_each_reached_and_failures(tmp_path, captured):
    finals = {"standard": _snap(2.0, 1.0), "selective": _snap(1.07, 1.2)}
    render.comparison_figure(finals, tmp_path / "c.png", "demo", 0.5,
                             notes={"selective": "FAILED at t = 1.08 s"})
    fig = captured["c.png"]
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert any("selective, t = 1.070 s" in t and "FAILED at t = 1.08 s" in t for t in titles)
    assert any("standard, t = 2.000 s" in t for t in titles)
    heading = fig._suptitle.get_text()
    assert "t = 2.000 s" not in heading.split("\n")[0] or "own t" in heading
    assert "selective: FAILED at t = 1.08 s" in heading


def test_colour_bars_are_no_taller_than_their_plots_and_ticks_are_formatted(tmp_path, captured):
    render.comparison_figure({"a": _snap(1.0, 1.0), "b": _snap(1.0, 0.5)},
                             tmp_path / "c.png", "demo", 0.5)
    fig = captured["c.png"]
    renderer = fig.canvas.get_renderer()
    pairs = [(ax, im.colorbar.ax) for ax in fig.axes for im in ax.images if im.colorbar]
    assert len(pairs) == 3, "one colour bar per field"
    for parent, bar in pairs:
        assert bar.get_window_extent(renderer).height <= parent.get_window_extent(renderer).height + 1
        labels = [t.get_text() for t in bar.yaxis.get_ticklabels() if t.get_text()]
        assert labels and all("Pa" in t for t in labels)
        assert not any(t.replace("\u2212", "-").lstrip("-").isdigit() and len(t) > 4 for t in labels)


def test_frame_writer_colour_bar_matches_the_plot(tmp_path):
    snaps = [_snap(0.0, 1.0), _snap(0.1, 2.0)]
    view = render.View.of(snaps, 0.5)
    writer = render.FrameWriter("sxx", "demo", view, (-2e6, 2e6), note="run FAILED at t = 0.1 s")
    try:
        writer.write(snaps[1], tmp_path / "f.png")
        renderer = writer.fig.canvas.get_renderer()
        bar = writer.image.colorbar.ax
        assert (bar.get_window_extent(renderer).height
                <= writer.ax.get_window_extent(renderer).height + 1)
        assert "run FAILED at t = 0.1 s" in writer.heading.get_text()
    finally:
        writer.close()


def test_a_failed_method_is_marked_in_every_output(tmp_path, captured):
    """One method that finishes, one that fails (a gravity far past what the beam takes): the
    comparison's figures, the failed run's frames, summary.md and diagnostics.md say which
    failed and when; the frames of the two share one colour range."""
    base = with_overrides(get_scenario("cantilever-elastic").config,
                          {"cell_size": 1.0, "t_end": 0.1})
    heavy = with_overrides(base, {"gravity": 1.0e5})
    folder = tmp_path / "cmp"
    folder.mkdir()
    results = {}
    frame_writers = []
    original = render.FrameWriter.__init__

    def spy(self, field, title, view, clim, note=None):
        frame_writers.append((title, field, clim, note))
        original(self, field, title, view, clim, note)

    render.FrameWriter.__init__ = spy
    try:
        for label, config in (("standard", base), ("gimp", heavy)):
            sub = folder / label
            sub.mkdir()
            results[label] = run_case(config, parse_method(label), "cantilever-elastic", sub,
                                      draw_frames=False)
        assert results["standard"].summary["status"] == "ok"
        assert results["gimp"].summary["status"] == "failed"
        t_fail = results["gimp"].summary["failure"]["t"]
        draw_comparison(base, [parse_method("standard"), parse_method("gimp")], results,
                        "cantilever-elastic", folder)
    finally:
        render.FrameWriter.__init__ = original
    mark = f"FAILED at t = {t_fail:.4g} s"
    for name in ("comparison.png", "energy.png", "tip.png"):
        assert mark in _texts(captured[name]), name
    gimp_frames = [w for w in frame_writers if w[0].startswith("gimp")]
    assert gimp_frames and all(mark in (w[3] or "") for w in gimp_frames)
    assert all(w[3] is None for w in frame_writers if w[0].startswith("standard"))
    for field in ("sxx", "sxy", "mises"):  # one colour range per field across the methods
        assert len({w[2] for w in frame_writers if w[1] == field}) == 1
    for name in ("summary.md", "diagnostics.md"):
        text = (folder / name).read_text()
        assert text.startswith(f"# ") and "cantilever-elastic" in text.splitlines()[0]
        assert f"gimp: {mark}" in text and "## Definitions" in text
        assert "**energy balance error (rel.)**" in text
    status = json.loads((folder / "comparison.json").read_text())["status"]
    assert status == {"standard": "ok", "gimp": "failed"}
