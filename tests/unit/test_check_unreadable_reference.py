"""tora-cosim check names a reference it cannot read."""

from orchestrator.tora.cli import main


def test_check_reports_a_reference_it_cannot_read(tmp_path, capsys):
    bogus = tmp_path / "bogus.csv"
    bogus.write_text("not,a,result\n1,2,3\n")
    assert main(["check", str(bogus), "--reference", str(bogus)]) == 2
    assert "first column must be 'time'" in capsys.readouterr().err
