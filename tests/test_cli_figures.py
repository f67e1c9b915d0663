"""The figures of `nip-twin chart` and `nip-twin orbits --plot` (issue 23 item 15): a PNG of
the stated size whose text boxes (title, axis labels, tick labels, speed labels, legend) do
not overlap one another, by matplotlib's own rendered extents (``get_window_extent``); the
chart has a legend and warns when its speed grid is too coarse for the lobes.
"""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

from nip_twin import atomic, plots  # noqa: E402
from nip_twin.params import NipParameters  # noqa: E402


@pytest.fixture
def captured(monkeypatch):
    """The figures saved (before they are closed), by the one function that saves them."""
    figs = []
    real = atomic.save_figure

    def keep(fig, path, **kw):
        real(fig, path, **kw)
        figs.append(fig)

    monkeypatch.setattr(plots, "save_figure", keep)
    import nip_twin.cli.orbits as orbits_cli

    monkeypatch.setattr(orbits_cli, "save_figure", keep)
    return figs


def _drawn_texts(fig, r):
    """(text, box) of every text the figure draws: titles, axis labels, the tick labels of
    the ticks drawn (matplotlib keeps labels of ticks outside the view, not drawn), offset
    texts, texts placed on the axes; each legend as one box."""
    out = [(t.get_text(), t.get_window_extent(r)) for t in fig.texts]
    for ax in fig.axes:
        texts = [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label,
                 ax.xaxis.offsetText, ax.yaxis.offsetText, *ax.texts]
        for axis in (ax.xaxis, ax.yaxis):
            texts += [t.label1 for t in axis._update_ticks()]
        out += [(t.get_text(), t.get_window_extent(r)) for t in texts if t.get_visible() and t.get_text().strip()]
        if ax.get_legend() is not None:
            out.append(("legend", ax.get_legend().get_window_extent(r)))
    return out


def _canvas(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)        # the figure was closed after saving: draw it again
    canvas.draw()
    return canvas.get_renderer()


def _overlaps(fig):
    """Pairs of drawn texts whose rendered boxes overlap."""
    boxes = _drawn_texts(fig, _canvas(fig))
    return [(a, b) for (a, ba), (b, bb) in itertools.combinations(boxes, 2) if ba.overlaps(bb)]


def test_chart_text_does_not_overlap_and_has_a_legend(tmp_path, captured):
    out = tmp_path / "c.png"
    data = plots.chart_figure(NipParameters.default(), out, n=20)
    fig = captured[-1]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = fig.get_size_inches() * fig.dpi
    import struct

    png_w, png_h = struct.unpack(">II", out.read_bytes()[16:24])
    assert (png_w, png_h) == (round(w), round(h))
    assert fig.axes[0].get_legend() is not None
    assert _overlaps(fig) == []
    assert "aliasing_warning" not in data


def test_chart_warns_of_a_speed_grid_too_coarse_for_the_lobes(tmp_path, captured):
    data = plots.chart_figure(NipParameters.default(), tmp_path / "c.png", speeds_mpm=(10.0, 3000.0), n=20)
    assert "aliasing" in data["aliasing_warning"]
    assert _overlaps(captured[-1]) == []


def test_orbits_plot_text_does_not_overlap_and_legend_lists_only_what_is_drawn(tmp_path, captured):
    from nip_twin import cli

    out = tmp_path / "o.png"
    rc = cli.main(["orbits", "--speed-mpm", "480", "--hold", "penetration", "--near-mm", "1.03",
                   "--range-mm", "1.0", "1.06", "--points", "4", "--harmonics", "8", "--plot", str(out)])
    assert rc == 0 and out.is_file()
    fig = captured[-1]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "stable orbit" in labels and "unstable orbit" not in labels      # a supercritical branch, all stable
    assert "480 m/min" in fig.axes[0].get_title()
    assert _overlaps(fig) == []


def test_time_history_figure_text_does_not_overlap(tmp_path, captured):
    """Fig. 5 (the report's time histories; here 2 speeds, 3 s each): row labels, the third
    column's x label and the title in the frame, not on one another."""
    out = tmp_path / "f5.png"
    plots.time_history_figure(NipParameters.default(), out, speeds_mpm=(480.0, 490.0), duration_s=3.0)
    fig = captured[-1]
    assert out.is_file() and _overlaps(fig) == []
    frame = fig.bbox
    for text, b in _drawn_texts(fig, _canvas(fig)):       # nothing clipped at the figure's edge
        assert b.x0 >= frame.x0 - 1 and b.x1 <= frame.x1 + 1 and b.y0 >= frame.y0 - 1 and b.y1 <= frame.y1 + 1, text
