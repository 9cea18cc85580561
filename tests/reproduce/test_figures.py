"""The reproduction's figures: tick labels that never run into each other (issue 26 item 2)."""

from mimic.reproduce import figures


def test_the_table5_figures_tick_labels_do_not_overlap(tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.append(fig) or path.name)
    figures.residual_spectrum(tmp_path, [(0.07, 0.003, 0.004), (0.17, 0.03, 0.04)], 0.2)
    (fig,) = drawn
    fig.tight_layout()
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            labels = [t for t in axis.get_ticklabels(which="both") if t.get_visible() and t.get_text()]
            boxes = sorted((t.get_window_extent(renderer) for t in labels), key=lambda b: (b.x0, b.y0))
            assert len(boxes) >= 4
            for a, b in zip(boxes, boxes[1:]):
                assert not a.overlaps(b), (axis.axis_name, [t.get_text() for t in labels])
