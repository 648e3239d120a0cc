"""Drop-in swap of the tire: the front corner with ``PlaybackTire`` in place of ``Tire``, SSD only.

The swapped system is a copy of ``ssp/SystemStructure.ssd`` in which only the ``tire`` component
changes (the component name stays ``tire``):

* its ``source`` points to ``resources/PlaybackTire.fmu``;
* its connectors are those of the checked-in SSD that the new FMU has (the contract's and
  ``spin_rate``; ``Tire``'s internal outputs such as ``u_x`` go);
* its parameters come from an inline parameter set in the SSD, since the F150 set binds
  ``Tire``'s structural parameters (``mT`` ...) that a playback tire does not have; the
  suspension and steering keep their bindings of the F150 and Thesis sets, unchanged.

The FMUs and the parameter-set files are copied next to the SSD. Both systems run through the same
``master.run`` call with the same arguments (``RUN``); no master code knows which tire it runs.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.constants import lbf
from tire_reference import fixed_hub_forces

from fmus.tire.equations import TireModel
from master.simulation import run
from master.ssp import SSC_NS, SSD_NS, SSV_NS, load_system
from master.ssp_writer import validate_ssd_schema
from nibble import parameter_sets
from nibble.fmu_run import simulate_fmu
from nibble.nvh import SUMMARY_VARIABLES, nibble_summary
from nibble.signals import harmonic_amplitude

pytestmark = pytest.mark.slow  # three 2 s front-corner runs

REPO = Path(__file__).resolve().parents[2]
SPEED = 33.528  # 75 mph, the tire's default speed input
R = 0.38195
IMBALANCE_KG = 0.028  # the default nibble case (28 g), here on the tread ring in both tires
#: The one master call both systems go through.
RUN = {"stop_time": 2.0, "step": 5e-4, "record": SUMMARY_VARIABLES}
#: The playback tire's lateral model is the thesis's steady Fy = C_alpha toe without Mz_contact; the
#: comparison is of the replayed in-plane hub forces, so our Tire runs with that lateral model too
#: (its default transient slip and contact moment change the 75 mph case by ~30 %).
SAME_LATERAL_MODEL = {
    # the imbalance the playback harmonics are measured with (fixed_hub_harmonics), not the rim
    # weight of the F150 set: the playback tire replays the ring's forces
    "tire.imbalance_mass": IMBALANCE_KG,
    "tire.counterbalance_mass": 0.0,
    "tire.relaxation_length": 0.0,
    "tire.toe_only_slip_angle": True,
    "tire.no_contact_moment": True,
}
#: A playback tire that is a pure force source (no hub impedance).
PURE_SOURCE = {"radial_stiffness": 0.0, "radial_damping": 0.0, "moving_mass_x": 0.0, "moving_mass_z": 0.0}


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def write_swapped_system(directory: Path, fmu_path, tire_parameters: dict[str, float] | None) -> Path:
    """A system directory: copies of the three FMUs in use and of the parameter sets, and the SSD.

    ``tire_parameters`` None writes the checked-in SSD unchanged (our Tire); a dict swaps in the
    playback tire with these parameter values (see the module docstring for what changes)."""
    from fmpy import read_model_description

    shutil.copytree(REPO / "ssp" / "resources", directory / "resources")
    tire_model = "Tire" if tire_parameters is None else "PlaybackTire"
    for model in (tire_model, "Suspension", "Steering"):
        shutil.copy(fmu_path(model), directory / "resources" / f"{model}.fmu")
    for prefix, ns in (("ssd", SSD_NS), ("ssc", SSC_NS), ("ssv", SSV_NS), ("nibble", "urn:nibble:master:1")):
        ET.register_namespace(prefix, ns)
    tree = ET.parse(REPO / "ssp" / "SystemStructure.ssd")
    system = tree.getroot().find(_q(SSD_NS, "System"))
    if tire_parameters is not None:
        variables = {v.name for v in read_model_description(str(fmu_path("PlaybackTire"))).modelVariables}
        component = next(c for c in system.find(_q(SSD_NS, "Elements")) if c.get("name") == "tire")
        component.set("source", "resources/PlaybackTire.fmu")
        connectors = component.find(_q(SSD_NS, "Connectors"))
        for connector in list(connectors):
            if connector.get("name") not in variables:
                connectors.remove(connector)
        bindings = component.find(_q(SSD_NS, "ParameterBindings"))
        for binding in list(bindings):
            bindings.remove(binding)
        binding = ET.SubElement(bindings, _q(SSD_NS, "ParameterBinding"))
        values = ET.SubElement(binding, _q(SSD_NS, "ParameterValues"))
        # named as the suspension's and steering's default set, so the three form one set
        parameter_set = ET.SubElement(values, _q(SSV_NS, "ParameterSet"), version="1.0", name="F150")
        parameters = ET.SubElement(parameter_set, _q(SSV_NS, "Parameters"))
        # the speed input is driven by no connection: the SSD gives it its value
        for key, value in {"speed": SPEED, **tire_parameters}.items():
            parameter = ET.SubElement(parameters, _q(SSV_NS, "Parameter"), name=key)
            ET.SubElement(parameter, _q(SSV_NS, "Real"), value=repr(float(value)))
    ssd = directory / "SystemStructure.ssd"
    tree.write(ssd, xml_declaration=True, encoding="UTF-8")
    return directory


def fixed_hub_harmonics(fmu_path) -> dict[str, float]:
    """First- and second-order hub-force harmonics of our Tire FMU with the hub fixed, at SPEED with
    the .ssv's imbalance, as playback parameters (A cos(order th + phase), th = wheel_angle)."""
    result = simulate_fmu(
        fmu_path("Tire"),
        1.0,
        1e-3,
        parameters={"imbalance_mass": IMBALANCE_KG, "counterbalance_mass": 0.0},
        outputs=["Fx_hub", "Fz_hub", "wheel_angle"],
    )
    steady = result["time"] >= 0.5  # the sidewall transients have died out (overdamped, < 0.1 s)
    theta = result["wheel_angle"][steady]
    harmonics = {}
    for axis in ("x", "z"):
        for order in (1, 2):
            basis = np.column_stack([np.cos(order * theta), np.sin(order * theta), np.ones_like(theta)])
            (a, b, _), *_ = np.linalg.lstsq(basis, result[f"F{axis}_hub"][steady], rcond=None)
            harmonics[f"F{axis}{order}"] = math.hypot(a, b)
            harmonics[f"F{axis}{order}_phase"] = math.atan2(-b, a)
    return harmonics


@pytest.fixture(scope="module")
def native_units(native_archive):
    """The native build's FMU of each unit: the swap is of one FMU for another, whichever build
    (the native units equal the pythonfmu ones to 1e-9, tests/native), and their runs are fast."""
    from nibble.defaults import NATIVE_DIST

    return lambda model: NATIVE_DIST / f"{model}.fmu"


@pytest.fixture(scope="module")
def tire_harmonics(native_units) -> dict[str, float]:
    return fixed_hub_harmonics(native_units)


@pytest.fixture(scope="module")
def runs(native_units, tire_harmonics, tmp_path_factory) -> dict[str, object]:
    """The same master.run call on the original system and on two playback systems."""
    root = tmp_path_factory.mktemp("dropin_swap")
    # as the F150 set's Tire; no rim weight: the harmonics replay the ring's imbalance
    lateral = {"C_alpha": parameter_sets.values("f150")["tire.C_alpha"], "counterbalance_mass": 0.0}
    cases = {
        "Tire": None,
        # default hub impedance: rigid rolling wheel, radial rate
        "PlaybackTire": dict(tire_harmonics) | lateral,
        "PlaybackTire as a force source": {**tire_harmonics, **PURE_SOURCE} | lateral,
    }
    return {
        label: run(
            write_swapped_system(root / f"case{i}", native_units, p),
            **RUN,
            parameters=SAME_LATERAL_MODEL if p is None else None,
        )
        for i, (label, p) in enumerate(cases.items())
    }


def test_swapped_ssd_is_valid_ssp_and_only_the_tire_component_changed(fmu_path, tmp_path):
    original = load_system(REPO / "ssp")
    swapped_dir = write_swapped_system(tmp_path / "swap", fmu_path, {"Fx1": 10.0})
    validate_ssd_schema(swapped_dir / "SystemStructure.ssd")
    swapped = load_system(swapped_dir)
    assert [c.name for c in swapped.components] == ["tire", "suspension", "steering"]
    assert swapped.component("tire").source == "resources/PlaybackTire.fmu"
    assert swapped.connections == original.connections
    for name in ("suspension", "steering"):
        assert swapped.component(name) == original.component(name)
    # The suspension and steering get exactly the F150.ssv values; the tire its own inline set.
    tire_keys = {k for k in original.parameters if k.startswith("tire.")}
    assert {k: v for k, v in original.parameters.items() if k not in tire_keys} == {
        k: v for k, v in swapped.parameters.items() if not k.startswith("tire.")
    }
    assert swapped.parameters["tire.Fx1"].value == 10.0
    assert swapped.parameters["tire.speed"].value == SPEED  # the input no connection drives
    assert not tire_keys & set(swapped.parameters) - {"tire.Fx1", "tire.speed"}


def test_played_back_force_reaches_the_hub_and_excites_the_steering(fmu_path, tmp_path):
    """A pure force source: the hub force is the played-back force whatever the hub does, and the
    tie rod and steering wheel respond at the wheel order."""
    played = {"Fx1": 120.0, "Fx1_phase": 0.4, "Fz1": 200.0, "Fz1_phase": -0.7, "Fx2": 30.0, **PURE_SOURCE}
    played["counterbalance_mass"] = 0.0  # only the played-back force
    result = run(
        write_swapped_system(tmp_path / "swap", fmu_path, played),
        stop_time=1.0,
        step=5e-4,
        record=SUMMARY_VARIABLES,
    )
    summary = nibble_summary(result.time, result.columns)
    assert summary.wheel_order_hz == pytest.approx(SPEED / R / (2 * math.pi), rel=1e-9)
    theta = result["tire.wheel_angle"]
    # The suspension's input is the tire's output at the wheel order (1st and 2nd) and the static load.
    np.testing.assert_allclose(
        result["suspension.Fx_hub"], 120.0 * np.cos(theta + 0.4) + 30.0 * np.cos(2 * theta), atol=1e-9
    )
    np.testing.assert_allclose(result["suspension.Fz_hub"], 6500.0 + 200.0 * np.cos(theta - 0.7), atol=1e-9)
    window = result.time >= 0.5
    t, f = result.time[window], summary.wheel_order_hz
    assert harmonic_amplitude(t, result["tire.Fz_hub"][window], f) == pytest.approx(200.0, rel=1e-3)
    # 120 N of Fx1 is ~1.5x the force of the 28 g imbalance: at least the quasi-static tie-rod force
    # (0.46 N per N of Fx at the wheel centre, toe free, rack held: docs/MODEL.md, Suspension),
    # and the steering wheel at least on the column's mass line r_p / (Isw (1 + N)) per N of tie rod,
    # which bounds it above the column's resonance (nibble/report/consistency.py; f150: r_p 7.856 mm,
    # Isw 0.06 kg.m2, boost ratio N 2.30; the column is at 9.2 Hz, the wheel order at 14 Hz).
    assert summary.tie_rod_force_lbf * lbf > 0.46 * 120.0
    mass_line = 0.007856 / (0.06 * (1 + 2.297))  # rad/s2 per N
    assert summary.sw_acc_deg_s2 > math.degrees(mass_line) * summary.tie_rod_force_lbf * lbf
    # the wheel turns at the wheel order: its angle amplitude is about 0.04 deg
    assert harmonic_amplitude(t, result["steering.sw_angle"][window], f) > 1e-4  # rad


def test_same_master_call_runs_both_tires_and_matching_harmonics_give_matching_nibble(runs, tire_harmonics):
    """Playback configured with the harmonics our Tire produces at a fixed hub at 75 mph.

    Measured on the F150 corner (2 s, 0.5 ms, the last whole periods of the second half; 28 g on the
    tread ring, Tire's lateral model set to the playback tire's, SAME_LATERAL_MODEL, and the same
    C_alpha): SW acceleration 285 deg/s2 and tie-rod force 17.0 lbf with Tire, 289 and 17.3 with
    PlaybackTire at its default hub impedance (+1.2 %, +1.5 %), 245 and 16.4 with the playback tire
    as a pure force source (-14 %, -3 %: the column's stick-slip friction, near its break-away,
    answers a few per cent less tie-rod force with several times that less SW acceleration).
    A blocked force replayed on a moving hub needs the tire's reaction to hub
    motion; on this corner the knuckle carries the wheel assembly (M_T - M_ring) and the hub hardly
    moves fore-aft at the wheel order: Tire's coupled fore-aft hub force is 93.5 N against 90.4 N
    with the hub fixed, the playback tire's 94.5 N. So the impedance changes the answer by ~3 % here (it
    mattered on App. C's corner without the wheel assembly, where the hub force fell to 49 N); the
    test holds the swap to 5 % and checks that the hub forces follow the same relation."""
    # the blocked forces the playback replays are the ring's (hand derivation, tests/tire_reference.py)
    blocked = {"imbalance_mass": IMBALANCE_KG, "counterbalance_mass": 0.0}  # as fixed_hub_harmonics
    reference = fixed_hub_forces(TireModel(blocked).p.values, SPEED)
    assert tire_harmonics["Fx1"] == pytest.approx(abs(reference["Fx_hub"]), rel=1e-3)
    assert tire_harmonics["Fz1"] == pytest.approx(abs(reference["Fz_hub"]), rel=1e-3)
    summaries = {label: nibble_summary(r.time, r.columns) for label, r in runs.items()}
    for label, r in runs.items():
        assert r.status == "complete", label
        assert summaries[label].wheel_order_hz == pytest.approx(SPEED / R / (2 * math.pi), rel=1e-6), label
    ours = summaries["Tire"]
    playback = summaries["PlaybackTire"]
    source = summaries["PlaybackTire as a force source"]
    assert ours.sw_acc_deg_s2 > 100.0  # the 28 g case moves the wheel: not two zeros agreeing
    assert playback.sw_acc_deg_s2 == pytest.approx(ours.sw_acc_deg_s2, rel=0.05)
    assert playback.tie_rod_force_lbf == pytest.approx(ours.tie_rod_force_lbf, rel=0.05)
    # The hub forces: with its impedance the playback tire's coupled fore-aft force follows Tire's;
    # as a force source it is exactly the blocked force.
    assert playback.fx_hub_n == pytest.approx(ours.fx_hub_n, rel=0.03)
    assert source.fx_hub_n == pytest.approx(tire_harmonics["Fx1"], rel=1e-3)
    assert source.tie_rod_force_lbf == pytest.approx(ours.tie_rod_force_lbf, rel=0.05)
    assert source.sw_acc_deg_s2 == pytest.approx(ours.sw_acc_deg_s2, rel=0.2)  # the friction (docstring)
