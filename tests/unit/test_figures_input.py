"""Figures from made-up results: a limited range marks what lies beyond, and plot refuses a
file that is no result."""

from orchestrator.tora.cli import main


def test_a_limited_range_marks_and_states_what_lies_beyond():
    """No silent clipping: spikes beyond the shared range get edge markers and a note
    with the true extremes, on every panel that has them."""
    import numpy as np

    from orchestrator.tora.style import limit_with_marks, new_figure

    time = np.linspace(0.0, 1.0, 5000)
    calm = np.sin(2 * np.pi * time)
    spiky = calm.copy()
    spiky[[100, 2500]] = [-54.0, 77.0]
    figure, axes = new_figure(2, 3.0)
    limit_with_marks(axes, [[calm], [spiky]], [time, time], "N m")
    assert axes[0].get_ylim() == axes[1].get_ylim() and axes[1].get_ylim()[1] < 77.0
    notes = [t.get_text() for t in axes[1].texts]
    assert any("2 points" in n and "-54" in n and "77" in n and "N m" in n for n in notes)
    assert not axes[0].texts  # nothing beyond the range there, nothing to state
    markers = [line for line in axes[1].lines if line.get_marker() in ("^", "v")]
    assert sum(len(line.get_xdata()) for line in markers) == 2


def test_plot_refuses_a_file_that_is_no_result(tmp_path, capsys):
    junk = tmp_path / "junk.csv"
    junk.write_text("a,b\n1,2\n")
    assert main(["plot", str(junk)]) == 2
    assert "first column must be 'time'" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
