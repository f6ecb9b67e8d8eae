"""Every figure of a reproduction exists in both formats and is fit to print; the plot
command and the stability map draw in the same style."""

import struct
import subprocess
import sys

import pandas as pd
import pytest

from orchestrator.tora.cli import main
from orchestrator.tora.figures import FIGURES
from orchestrator.tora.scenarios import SCENARIOS
from orchestrator.tora.supplementary_figures import EXTRA_FIGURES

MIN_DPI = 200
#: A single journal column, the width the figures are drawn for [in].
COLUMN_INCHES = 3.5


def png_size_and_dpi(path):
    """Width and height from IHDR, and the resolution from pHYs (dots per inch)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    width, height = struct.unpack(">II", data[16:24])
    at = data.find(b"pHYs")
    assert at > 0, f"{path}: no pHYs chunk"
    per_x, _, unit = struct.unpack(">IIB", data[at + 4:at + 13])
    assert unit == 1  # metres
    return width, height, per_x * 0.0254


def check_png(path, min_width_inches=COLUMN_INCHES):
    width, height, dpi = png_size_and_dpi(path)
    assert dpi >= MIN_DPI - 0.5, (path, dpi)
    assert width >= MIN_DPI * min_width_inches and height >= MIN_DPI * 1.5, (path, width, height)


def check_pdf(path):
    data = path.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 10_000, path


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_every_figure_is_written_as_pdf_and_png_at_print_resolution(reproduction, scenario):
    out, results = reproduction
    folder = out / scenario
    stems = [stem for stem, _, _ in FIGURES] + list(EXTRA_FIGURES)
    assert len(stems) == 15
    for stem in stems:
        png, pdf = folder / f"{stem}.png", folder / f"{stem}.pdf"
        assert png.stat().st_size > 20_000, png
        check_png(png)
        check_pdf(pdf)
    assert sorted(results[scenario]["figures"]) == sorted(str(folder / f"{s}.{e}") for s in stems for e in ("pdf", "png"))


def test_plot_draws_any_result_csv(reproduction, tmp_path, capsys):
    out, _ = reproduction
    csv = out / "near-consistent" / "adaptive.csv"
    png = tmp_path / "default.png"
    assert main(["plot", str(csv), "--out", str(png)]) == 0
    check_png(png)
    pdf = tmp_path / "chosen.pdf"
    assert main(["plot", str(csv), "--columns", "Q1", "plant.q2", "contraction", "--out", str(pdf)]) == 0
    check_pdf(pdf)
    assert not (tmp_path / "chosen.png").exists()
    # A CSV with bare names (what `fmpy simulate` writes for one FMU) works too.
    bare = tmp_path / "plant.csv"
    frame = pd.read_csv(csv, usecols=["time", "plant.q1", "plant.q2"]).rename(columns=lambda c: c.split(".")[-1])
    frame.to_csv(bare, index=False)
    assert main(["plot", str(bare)]) == 0
    check_png(tmp_path / "plant.png")
    capsys.readouterr()


@pytest.mark.parametrize("arguments, message", [
    (["--columns", "nonsense"], "no such column"),
    (["--columns", "q1", "--out", "x.svg"], "choose a .png or .pdf"),
])
def test_plot_refuses_bad_input_in_one_line(reproduction, tmp_path, capsys, arguments, message):
    out, _ = reproduction
    csv = out / "independent" / "adaptive.csv"
    arguments = [a if a != "x.svg" else str(tmp_path / a) for a in arguments]
    assert main(["plot", str(csv), *arguments]) == 2
    error = capsys.readouterr().err.strip()
    assert message in error and "\n" not in error


def test_stability_map_marks_where_the_q2_loop_stops_converging(system_file, tmp_path):
    """A 2 x 2 grid around the paper's point: beyond the edge (large |Ac2|, large model
    error) the slot-end error is far larger and the estimate alternates.  Run as a user
    runs it, in a process of its own (its Dask cluster then leaves nothing behind)."""
    completed = subprocess.run(
        [sys.executable, "-m", "orchestrator.tora.cli", "reproduce", "--stability-map", "--system", str(system_file),
         "--out", str(tmp_path), "--stop-time", "4.5", "--map-gains=-3:-1:2", "--map-factors", "1.25:1.75:2",
         "--workers", "2", "--no-progress"],
        capture_output=True, text=True, timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    assert "paper's point Ac = -2, factor 1.5" in completed.stdout
    folder = tmp_path / "stability_map"
    assert not (folder / "INCOMPLETE").exists()  # removed once everything is written
    check_png(folder / "stability_map.png")
    check_pdf(folder / "stability_map.pdf")
    rows = pd.read_csv(folder / "stability_map.csv")
    assert len(rows) == 4 and (rows["status"] == "ok").all()
    cell = {(r.gain, r.factor): r for r in rows.itertuples()}
    # theory: dG/dr = 1 + 0.2912 Ac phi^3 -> -2.35 at (-3, 1.75), +0.43 at (-1, 1.25)
    beyond, inside = cell[(-3.0, 1.75)], cell[(-1.0, 1.25)]
    assert beyond.max_slot_end_error > 10 * inside.max_slot_end_error
    assert beyond.alternating_share > 0.3 > inside.alternating_share


def test_an_unknown_scenario_is_one_line(system_file, tmp_path, capsys):
    assert main(["reproduce", "--scenario", "nope", "--system", str(system_file), "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err.strip()
    assert "unknown scenario" in error and "independent" in error and "\n" not in error
