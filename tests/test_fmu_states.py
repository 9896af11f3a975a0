"""FMU states and steps that cannot hurt the host (issue 20): the native FMUs refuse a forged, foreign,
truncated or malformed FMU state and an absurd step with fmi2Error and a log line, before using it.

Every FMU state, in memory and serialised, starts with a header (fmu_src/native/fmi2_layer.h,
``StateHeader``): tag, format version, model identifier, GUID and size; its contents are
range-checked (the layer's fields and the model's ``model_check_state``) before they are used, and
a pointer the instance did not hand out is refused without being read. The calls that crashed or
hung the FMUs before run in a child process, so that a crash fails the test instead of killing
pytest. The offsets of the fields a test changes come from the FMU's own sources
(:func:`native_tools.state_layout`).
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import struct
import time
from pathlib import Path

import pytest
from fmpy.fmi2 import fmi2FMUstate
from native_tools import ERROR, OK, Instance, run_python, state_layout

from fmu_src.native.build import HERE as NATIVE_SOURCES
from fmu_src.native.build import MAX_SUBSTEPS, STATE_FORMAT_VERSION

FMUS = {"plant": "Pus6Plant", "controller": "Pus6Controller", "scenario": "Pus6Scenario"}
ROOT = Path(__file__).resolve().parent.parent
CONTROLLER_INTS = ("kind", "head", "count", "delay")
DELAY = 2  # the controller's delay line holds DELAY + 1 readings


def _in_child(function: str, *args: str) -> dict:
    """``function(*args)`` of this module in a fresh interpreter (a crash there fails the test, not
    pytest); its JSON result."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    code = f"import json, sys, test_fmu_states as t; print(json.dumps(t.{function}(*sys.argv[1:])))"
    out = run_python(code, *args, env=env, timeout=120)
    return json.loads(out.strip().splitlines()[-1])


def _home(fmu_dir: Path) -> tuple[list[float], list[float]]:
    """The plant's pose x and slider positions d at rest at its initial pose."""
    plant = Instance(fmu_dir / "Pus6Plant.fmu", "home")
    plant.initialise()
    x, d = plant.get(*(f"x[{i}]" for i in range(1, 7))), plant.get(*(f"d[{i}]" for i in range(1, 7)))
    plant.close()
    return x, d


def _controller(fmu_dir: Path, name: str = "controller") -> Instance:
    """A controller with encoder feedback (a delay line of DELAY + 1 readings) at the plant's initial
    pose, initialised and stepped 5 times, so that its line has turned."""
    x, d = _home(fmu_dir)
    unit = Instance(fmu_dir / "Pus6Controller.fmu", name)
    inputs = {f"{v}[{i + 1}]": x[i] for i in range(6) for v in ("x", "x_d")}
    inputs.update({f"d_meas[{i + 1}]": d[i] for i in range(6)})
    unit.initialise({"feedback": 1, "delay_samples": DELAY, **inputs})
    for k in range(5):
        unit.slave.doStep(k * 1e-3, 1e-3)
    return unit


def _result(unit: Instance, status: int) -> list:
    return [status, unit.errors()[-1] if status == ERROR and unit.errors() else ""]


# ---------------------------------------------------------------------------- forged contents
def forged_controller_states(fmu_dir: str, layout_json: str) -> dict:
    """Serialised and in-memory controller states with a valid header and altered delay-line
    fields: each answer, whether the instance was left as it was, and whether a step from a good
    state afterwards gives what it gave before any forgery (run in a child)."""
    layout = json.loads(layout_json)
    unit = _controller(Path(fmu_dir))
    state = unit.slave.getFMUstate()
    good = bytes(unit.slave.serializeFMUstate(state))
    unit.slave.doStep(5e-3, 1e-3)
    reference = unit.get("tau[1]", "x_meas[1]")
    unit.slave.setFMUstate(state)
    kind_vr, delay_vr = (layout["integer"] + 4 * unit.vr[n] for n in ("controller_kind", "delay_samples"))
    cases = {"head=7": {layout["head"]: 7}, "head=-1": {layout["head"]: -1}, "count=9": {layout["count"]: 9},
             "delay=100": {layout["delay"]: 100}, "delay=-1, delay_samples=-1": {layout["delay"]: -1, delay_vr: -1},
             "delay=101, delay_samples=101": {layout["delay"]: 101, delay_vr: 101},
             "kind=99, controller_kind=99": {layout["kind"]: 99, kind_vr: 99}}
    answers, unchanged = {}, True
    for case, fields in cases.items():
        before = unit.all_values()
        forged = bytearray(good)
        for offset, value in fields.items():
            struct.pack_into("<i", forged, offset, value)
        answers["serialised " + case] = _result(unit, unit.call("deSerializeFMUstate", bytes(forged)))
        unchanged &= unit.all_values() == before
        unit.slave.setFMUstate(state)  # a good state brings the instance back
    for case, fields in cases.items():  # the same written into a state's memory by the host
        saved = ctypes.string_at(state.value, len(good))
        for offset, value in fields.items():
            ctypes.memmove(state.value + offset, struct.pack("<i", value), 4)
        before = unit.all_values()
        answers["memory " + case] = _result(unit, unit.call("setFMUstate", state))
        unchanged &= unit.all_values() == before
        ctypes.memmove(state.value, saved, len(good))
    unit.slave.setFMUstate(state)
    unit.slave.doStep(5e-3, 1e-3)
    replay = unit.get("tau[1]", "x_meas[1]")
    unit.slave.freeFMUstate(state)
    unit.close()
    return {"answers": answers, "unchanged": unchanged, "replay": replay == reference}


def test_forged_controller_state_is_refused_not_a_crash(native_fmu_dir, tmp_path):
    """Issue 20: a serialised controller state with a valid header and an altered head or delay made
    the next fmi2DoStep segfault. Now each altered field is refused, naming it and its range."""
    layout = state_layout(native_fmu_dir / "Pus6Controller.fmu", tmp_path, CONTROLLER_INTS)
    found = _in_child("forged_controller_states", str(native_fmu_dir), json.dumps(layout))
    expected = {"head=7": f"head = 7, count = 3 outside 0..{DELAY} and 0..{DELAY + 1}",
                "head=-1": "head = -1", "count=9": "count = 9",
                "delay=100": f"delay = 100 but parameter delay_samples = {DELAY}",
                "delay=-1, delay_samples=-1": "delay = -1 (0..100)", "delay=101, delay_samples=101": "delay = 101 (0..100)",
                "kind=99, controller_kind=99": "kind = 99 (0.."}
    for where in ("serialised", "memory"):
        function = "fmi2DeSerializeFMUstate" if where == "serialised" else "fmi2SetFMUstate"
        for case, words in expected.items():
            status, message = found["answers"][f"{where} {case}"]
            assert status == ERROR, (where, case)
            assert message.startswith(f"{function}: refused FMU state of Pus6Controller: "), message
            assert words in message, (case, message)
    assert found["unchanged"], "a refused state changed the instance's variables"
    assert found["replay"], "after the refused states, a good one does not step as before"


def _forged_answers(unit: Instance, good: bytes, cases: dict) -> tuple[dict, bool]:
    """The answers to ``good`` (a serialised state) with each case's ``(offset, form, value)`` packed in, and whether
    every refused state left the instance's variables as they were."""
    answers, unchanged = {}, True
    for case, (offset, form, value) in cases.items():
        before = unit.all_values()
        forged = bytearray(good)
        struct.pack_into(form, forged, offset, value)
        answers[case] = _result(unit, unit.call("deSerializeFMUstate", bytes(forged)))
        unchanged &= unit.all_values() == before
    return answers, unchanged


def _assert_refused(found: dict, expected: dict[str, str], model: str) -> None:
    """Each forged case of ``found`` (:func:`_forged_answers`) refused by deserialisation with the words of
    ``expected``, and the instance left as it was."""
    for case, words in expected.items():
        status, message = found["answers"][case]
        assert status == ERROR, case
        assert message.startswith(f"fmi2DeSerializeFMUstate: refused FMU state of {model}: "), message
        assert words in message, (case, message)
    assert found["unchanged"], "a refused state changed the instance's variables"


def forged_child_states(fmu_dir: str, layout_json: str) -> dict:
    """Serialised plant states with the child's body (``child_body = 1``, stepped 3 times) whose child's state or
    flag was altered: each answer and whether the instance was left as it was (run in a child)."""
    layout = json.loads(layout_json)
    x, _ = _home(Path(fmu_dir))
    unit = Instance(Path(fmu_dir) / "Pus6Plant.fmu", "child")
    wanted = {f"child_wanted_pose[{j},{i + 1}]": x[i] + (0.01 if i == 0 else 0.0) for j in (1, 2, 3) for i in range(6)}
    unit.initialise({"child_body": 1, **wanted})
    for k in range(3):
        unit.slave.doStep(k * 1e-3, 1e-3)
    state = unit.slave.getFMUstate()
    good = bytes(unit.slave.serializeFMUstate(state))
    real, integer = layout["real"], layout["integer"]
    cases = {"y[2] = nan": (real + 8 * unit.vr["y[2]"], "<d", float("nan")),
             "y_dot[6] = inf": (real + 8 * unit.vr["y_dot[6]"], "<d", float("inf")),
             "state child_body = 0": (layout["child_body"], "<i", 0),
             "parameter child_body = 0": (integer + 4 * unit.vr["child_body"], "<i", 0)}
    answers, unchanged = _forged_answers(unit, good, cases)
    unit.slave.freeFMUstate(state)
    unit.close()
    return {"answers": answers, "unchanged": unchanged}


def test_forged_plant_state_with_the_child_is_refused_naming_what(native_fmu_dir, tmp_path):
    """A plant state with the child's body whose child's state is not finite, or whose flag differs from the
    parameter, is refused before it is used (model_check_state), naming the field."""
    layout = state_layout(native_fmu_dir / "Pus6Plant.fmu", tmp_path, ("child_body",))
    found = _in_child("forged_child_states", str(native_fmu_dir), json.dumps(layout))
    expected = {"y[2] = nan": "the child's state is not finite: y[2] = nan",
                "y_dot[6] = inf": "the child's state is not finite: y[6] = ",
                "state child_body = 0": "child_body = 0 but parameter child_body = 1",
                "parameter child_body = 0": "child_body = 1 but parameter child_body = 0"}
    _assert_refused(found, expected, "Pus6Plant")


def forged_assistance_states(fmu_dir: str, layout_json: str) -> dict:
    """Serialised controller states with the assistance (``assistance_mode = 1``, ``assistance_sync = 1``, stepped 3
    times at the plant's initial pose) whose reference or phase is not finite or whose mode or sync differs from the
    parameter: each answer and whether the instance was left as it was (run in a child)."""
    layout = json.loads(layout_json)
    x, _ = _home(Path(fmu_dir))
    unit = Instance(Path(fmu_dir) / "Pus6Controller.fmu", "assisting")
    inputs = {f"{v}[{i + 1}]": x[i] for i in range(6) for v in ("x", "x_d")}
    unit.initialise({"assistance_mode": 1, "assistance_sync": 1, "f_meas[1]": 2.0, **inputs})
    for k in range(3):
        unit.slave.doStep(k * 1e-3, 1e-3)
    state = unit.slave.getFMUstate()
    good = bytes(unit.slave.serializeFMUstate(state))
    cases = {"x_r[3] = nan": (layout["x_r[3]"], "<d", float("nan")),
             "assist_gain = inf": (layout["assist_gain"], "<d", float("inf")),
             "phase = nan": (layout["phase"], "<d", float("nan")),
             "state assist_sync = 0": (layout["assist_sync"], "<i", 0),
             "state assist_mode = 2": (layout["assist_mode"], "<i", 2),
             "parameter assistance_mode = 0": (layout["integer"] + 4 * unit.vr["assistance_mode"], "<i", 0)}
    answers, unchanged = _forged_answers(unit, good, cases)
    unit.slave.freeFMUstate(state)
    unit.close()
    return {"answers": answers, "unchanged": unchanged}


def test_forged_controller_state_with_the_assistance_is_refused_naming_what(native_fmu_dir, tmp_path):
    """A controller state whose assistance's reference, gain or phase is not finite, or whose mode or sync differs
    from the parameter, is refused before it is used (model_check_state), naming the field."""
    layout = state_layout(native_fmu_dir / "Pus6Controller.fmu", tmp_path, ("assist_mode", "assist_sync"),
                          ("x_r[3]", "assist_gain", "phase"))
    found = _in_child("forged_assistance_states", str(native_fmu_dir), json.dumps(layout))
    expected = {"x_r[3] = nan": "x_r[3] = nan (must be finite)", "assist_gain = inf": "assist_gain[0] = inf",
                "phase = nan": "phase[0] = nan", "state assist_sync = 0": "assist_sync = 0 but parameter assistance_sync = 1",
                "state assist_mode = 2": "assist_mode = 2 but parameter assistance_mode = 1",
                "parameter assistance_mode = 0": "assist_mode = 1 but parameter assistance_mode = 0"}
    _assert_refused(found, expected, "Pus6Controller")


# ---------------------------------------------------------------------------- foreign states
def foreign_states(fmu_dir: str) -> dict:
    """States that are not the controller instance's own, handed to it (run in a child)."""
    fmu_dir = Path(fmu_dir)
    plant = Instance(fmu_dir / "Pus6Plant.fmu", "plant")
    plant.initialise()
    plant_state = plant.slave.getFMUstate()
    plant_bytes = bytes(plant.slave.serializeFMUstate(plant_state))
    unit, other = _controller(fmu_dir), _controller(fmu_dir, "other controller")
    other.set({"x_d[1]": other.get("x_d[1]")[0] + 1e-3})  # so that the two differ
    other.slave.doStep(5e-3, 1e-3)
    other_state = other.slave.getFMUstate()
    other_bytes = bytes(other.slave.serializeFMUstate(other_state))
    freed = unit.slave.getFMUstate()
    freed_address = freed.value
    unit.slave.freeFMUstate(freed)
    copy = ctypes.create_string_buffer(other_bytes, len(other_bytes))  # a valid header, never handed out
    before = unit.all_values()
    answers = {
        "plant bytes": unit.call("deSerializeFMUstate", plant_bytes),
        "plant state": unit.call("setFMUstate", plant_state),
        "other instance's state": unit.call("setFMUstate", other_state),
        "freed state": unit.call("setFMUstate", fmi2FMUstate(freed_address)),
        "copy of a state": unit.call("setFMUstate", fmi2FMUstate(ctypes.addressof(copy))),
        "free the plant's state": unit.call("freeFMUstate", plant_state),
        "serialise the other's state": unit.call("serializeFMUstate", other_state),
    }
    # fmpy's logger proxy hands every instance's messages to the logger registered last
    messages = [text for inst in (plant, unit, other) for status, text in inst.messages if status >= ERROR]
    unchanged = unit.all_values() == before != other.all_values()
    moved = unit.slave.deSerializeFMUstate(other_bytes)  # between instances: through serialisation
    answers["other instance's bytes"] = unit.call("setFMUstate", moved)
    result = {"answers": answers, "messages": messages, "unchanged": unchanged,
              "moved": unit.all_values() == other.all_values(), "plant_guid": plant.description.guid}
    for inst, state in ((unit, moved), (other, other_state), (plant, plant_state)):
        inst.slave.freeFMUstate(state)
        inst.close()
    return result


def test_foreign_state_is_refused(native_fmu_dir):
    """Issue 20: fmi2SetFMUstate accepted another pus6 FMU's state (valgrind: invalid reads). Now a
    state of another FMU, another instance, a freed one or a copy at another address is refused
    without being read, and a state moves between instances only serialised."""
    found = _in_child("foreign_states", str(native_fmu_dir))
    answers, messages = found["answers"], found["messages"]
    refused = [case for case in answers if case != "other instance's bytes"]
    assert {case: answers[case] for case in refused} == dict.fromkeys(refused, ERROR)
    assert answers["other instance's bytes"] == OK and found["moved"]
    assert found["unchanged"]
    assert messages[0].startswith(f"fmi2DeSerializeFMUstate: an FMU state of Pus6Plant (GUID {found['plant_guid']}), "
                                  "not of this Pus6Controller (GUID {")
    functions = ["fmi2SetFMUstate"] * 4 + ["fmi2FreeFMUstate", "fmi2SerializedFMUstateSize"]
    assert len(messages) == 1 + len(functions)
    for message, function in zip(messages[1:], functions):
        assert re.match(rf"{function}: 0x[0-9a-f]+ is not an FMU state of this instance of Pus6Controller", message), \
            message


# ---------------------------------------------------------------------------- malformed bytes
@pytest.mark.parametrize("name", list(FMUS))
def test_truncated_or_malformed_serialised_state_is_refused(native_fmu_dir, tmp_path, name):
    """Issue 20: truncated, padded and header-altered bytes get fmi2Error and a line that says what
    is wrong with them; the instance keeps its variables; the good bytes still restore."""
    fmu = native_fmu_dir / f"{FMUS[name]}.fmu"
    layout = state_layout(fmu, tmp_path)
    unit = Instance(fmu, name)
    try:
        unit.initialise()
        good = bytes(unit.slave.serializeFMUstate(unit.slave.getFMUstate()))
        assert len(good) == layout["size"]
        size = len(good)
        header = layout["header"]

        def changed(offset: int, packed: bytes) -> bytes:
            return good[:offset] + packed + good[offset + len(packed):]

        cases = {
            good[:-1]: f"{size - 1} bytes given for an FMU state of {size} bytes (truncated or padded)",
            good[:-8]: f"{size - 8} bytes given for an FMU state of {size} bytes (truncated",
            good + b"\0": f"{size + 1} bytes given for an FMU state of {size} bytes (truncated or padded)",
            good[:header - 1]: f"{header - 1} bytes are too few for an FMU state of {FMUS[name]} ({size} bytes, "
                               "truncated?)",
            b"": "0 bytes are too few",
            changed(0, b"X"): "not an FMU state of a pus6 FMU",
            changed(8, struct.pack("<I", STATE_FORMAT_VERSION + 1)):
                f"an FMU state in format version {STATE_FORMAT_VERSION + 1}; this {FMUS[name]} reads version "
                f"{STATE_FORMAT_VERSION}",
            changed(16, struct.pack("<Q", size - 1)): f"the FMU state's header gives {size - 1} bytes",
            changed(12, struct.pack("<I", 8)): "(header 8)",
        }
        before = unit.all_values()
        for data, words in cases.items():
            assert unit.call("deSerializeFMUstate", data) == ERROR, words
            assert unit.errors()[-1].startswith("fmi2DeSerializeFMUstate: ") and words in unit.errors()[-1], \
                unit.errors()[-1]
            assert unit.all_values() == before
        restored = unit.slave.deSerializeFMUstate(good)
        unit.slave.setFMUstate(restored)
        unit.slave.freeFMUstate(restored)
        assert unit.all_values() == before
    finally:
        unit.close()


# ---------------------------------------------------------------------------- absurd steps
def huge_steps(fmu_dir: str) -> dict:
    """Each FMU stepped by 1e20 s, 1e15 s and more: status, message, seconds the call took, whether
    the variables stayed (run in a child with a timeout: 1e15 s used to hang the plant)."""
    fmu_dir = Path(fmu_dir)
    found = {}
    max_step = 1e-3
    cases = {"1e20": (0.0, 1e20), "1e15": (0.0, 1e15), "bound+1": (0.0, (MAX_SUBSTEPS + 1) * max_step),
             "t+h overflows": (1e308, 1e308)}
    for name, identifier in FMUS.items():
        for case, (t, h) in cases.items():
            unit = Instance(fmu_dir / f"{identifier}.fmu", name)
            unit.slave.setupExperiment(startTime=t)
            unit.slave.enterInitializationMode()
            if name == "plant":
                unit.set({"max_step": max_step})
            unit.slave.exitInitializationMode()
            before = unit.all_values()
            start = time.perf_counter()
            status = unit.call("doStep", t, h)
            found[f"{name} {case}"] = [*_result(unit, status), time.perf_counter() - start,
                                       unit.all_values() == before]
            unit.close()
    return found


def test_absurd_steps_are_refused_promptly(native_fmu_dir):
    """Issue 20: a plant step of 1e20 s returned fmi2OK without integrating (the substep count
    overflowed) and 1e15 s hung. Now a step that would need more than MAX_SUBSTEPS substeps, or whose
    end time is not finite, is refused before any conversion, at once, the state unchanged."""
    found = _in_child("huge_steps", str(native_fmu_dir))
    for case, h, needed in (("1e20", "1e+20", "1e+23"), ("1e15", "1e+15", "1e+18"),
                            ("bound+1", "1000.001", f"{MAX_SUBSTEPS + 1}")):
        status, message, seconds, unchanged = found[f"plant {case}"]
        assert status == ERROR and unchanged and seconds < 0.5, (case, found[f"plant {case}"])
        assert message == (f"Pus6Plant step at t = 0 s: communicationStepSize = {h} s would need {needed} inner steps "
                           f"of at most max_step = 0.001 s; at most {MAX_SUBSTEPS} are allowed in one step (take "
                           "shorter communication steps)"), message
    for name in FMUS:
        status, message, seconds, unchanged = found[f"{name} t+h overflows"]
        assert status == ERROR and unchanged, (name, message)
        assert "their sum finite" in message, message
        for case in ("1e20", "1e15"):
            assert found[f"{name} {case}"][2] < 0.5, (name, case, found[f"{name} {case}"])


# ---------------------------------------------------------------------------- defined once
def test_state_version_and_substep_bound_are_defined_once_in_python(native_fmu_dir, tmp_path):
    """The state format version and the substep bound reach the C through the config.h that
    fmu_src/native/build.py generates; no hand-written C file defines them or carries their values."""
    from native_tools import unpack

    config = (unpack(native_fmu_dir / "Pus6Plant.fmu", tmp_path / "plant") / "sources" / "config.h").read_text()
    assert f"#define PUS6_STATE_VERSION {STATE_FORMAT_VERSION} " in config
    assert f"#define PUS6_MAX_SUBSTEPS {MAX_SUBSTEPS}L " in config
    for source in sorted(NATIVE_SOURCES.glob("*.[ch]")):
        text = source.read_text()
        assert not re.search(r"#\s*define\s+PUS6_(STATE_VERSION|MAX_SUBSTEPS)\b", text), source.name
        assert not re.search(rf"\b{MAX_SUBSTEPS}\b|\b1e6\b", text), source.name
