"""Provenance names the FMUs that actually ran: a system with a swapped-in controller
FMU (a separate build, hence another GUID) shows that FMU's GUID and SHA-256."""

import hashlib
import json

from fmpy import read_model_description

from orchestrator.ssp import ComponentSpec, fmu_connectors, load_ssp, write_ssp
from orchestrator.tora.cli import main
from orchestrator.tora.system import build_default_system


def test_a_swapped_controller_shows_in_the_provenance(system_file, tmp_path, capsys):
    other = build_default_system(tmp_path / "other", native=False).parent / "SsgfptController.fmu"
    with load_ssp(system_file) as loaded:
        spec = loaded.spec
        original = spec.component("controller").fmu
        original_guid = read_model_description(str(original)).guid
        components = []
        for component in spec.components:
            fmu = other if component.name == "controller" else component.fmu
            inputs = [c.target_variable for c in spec.connections if c.target_instance == component.name]
            connectors = fmu_connectors(read_model_description(str(fmu)).modelVariables, inputs)
            components.append(ComponentSpec(component.name, fmu, dict(component.start_values), connectors))
        spec.components = components
        swapped = write_ssp(tmp_path / "swapped.ssp", spec)
    guid = read_model_description(str(other)).guid
    assert guid != original_guid
    out = tmp_path / "results"
    # A 1 s run: no q2 or q3 slot yet, which the figures must survive too.
    assert main(["reproduce", "--system", str(swapped), "--scenario", "near-consistent", "--stop-time", "1",
                 "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert not (out / "independent").exists()
    provenance = json.loads((out / "near-consistent" / "metrics.json").read_text())["provenance"]
    by_instance = {f["instance"]: f for f in provenance["fmus"]}
    assert by_instance["controller"]["guid"] == guid
    assert by_instance["controller"]["sha256"] == hashlib.sha256(other.read_bytes()).hexdigest()
    assert provenance["stop_time"] == 1.0 and provenance["system"] == str(swapped)
    frame_columns = (out / "near-consistent" / "adaptive.csv").read_text().splitlines()[0]
    assert "controller.contraction" in frame_columns
