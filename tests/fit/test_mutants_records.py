"""Recordings → datasets (nip_twin/fit/records.py) with stand-in readers: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing").

The readers (nip_twin.bags.load_recording, nip_twin.bags.selection.load_selection) are
replaced by stand-ins that return chosen arrays, so the module's own rules are checked
against their docstrings: the cut at the first operating-point change after the start
(a change at the start, or one that repeats the start's values, does not cut; 1e-9 s is the
start's tolerance), the operating point at the start, the overrides after '@' and their notes,
the static-force check at ±5 % of N0 under hold: load (just inside accepted, just outside
refused with the whole message) and its note under hold: penetration, and which signals a
plant's channels give (on the analysed stamps within a quarter sample, or a note).
(The real readers on real MCAP files: tests/fit/test_fit_cli.py, tests/fit/test_plant_bags.py.)
No fixture beyond pytest's monkeypatch (well under a second).
"""
import types

import numpy as np
import pytest

import nip_twin.bags
import nip_twin.bags.selection
from nip_twin.fit import records as R
from nip_twin.fit.dataset import FitError
from nip_twin.params import NipParameters

BASE = NipParameters.default()                            # 490 m/min, hold: load, N0 = 60 kN
N0 = BASE.static_force_N


def op(t, speed_mpm, force=None, held="load", thickness_mm=1.0):
    return types.SimpleNamespace(t_s=t, speed_mps=speed_mpm / 60.0, thickness_m=thickness_mm * 1e-3, held=held,
                                 nominal_force_N=force)


def own(t, ops, force_mean=N0, with_state=True, problems=(), chosen=None):
    rng = np.random.default_rng(0)
    rec = types.SimpleNamespace(problems=list(problems), operating_points=ops,
                                t_state=t if with_state else np.zeros(0), x1=1e-6 * rng.normal(size=t.size),
                                x2=1e-6 * rng.normal(size=t.size), force_state=force_mean + rng.normal(size=t.size),
                                t_force=t, force=force_mean + 2 * rng.normal(size=t.size))
    if chosen is not None:
        rec.chosen = chosen
    return rec


def patch_own(monkeypatch, rec):
    """The reader replaced: it returns ``rec`` for any path and records the paths asked for."""
    asked = []
    monkeypatch.setattr(nip_twin.bags, "load_recording", lambda path: asked.append(path) or rec)
    return asked


T = 10.0 + np.arange(200) * 1e-3                        # a recording's clock, not starting at 0


def test_own_recording_without_changes(monkeypatch):
    rec = own(T, [op(10.0, 480.0, force=N0)], problems=["p"], chosen=["c"])
    asked = patch_own(monkeypatch, rec)
    data, notes = R.dataset_from_recording("a.mcap", BASE)
    assert asked == ["a.mcap"]
    assert notes == ["p", "c"]
    assert data.t_s[0] == 0.0 and data.t_s[-1] == pytest.approx(0.199, rel=1e-12)
    assert data.quantities == ("x1", "x2", "force") and np.array_equal(data.signals["x1"], rec.x1)
    assert np.array_equal(data.signals["force"], rec.force_state)
    assert data.speed_mps == pytest.approx(8.0, rel=1e-15)
    assert (data.thickness_m, data.hold, data.nominal_force_N, data.nominal_penetration_m) == (
        BASE.thickness_m, "load", N0, None)
    assert data.name == "a.mcap"


def test_the_cut_at_the_first_change(monkeypatch):
    """A change at the start (within 1e-9 s) sets the start's values; a later one that repeats
    them does not cut; the first that changes one cuts there (samples before it kept)."""
    ops = [op(10.0 + 5e-10, 480.0, force=N0), op(10.05, 480.0, force=N0), op(10.1, 500.0, force=N0),
           op(10.15, 520.0, force=N0)]
    patch_own(monkeypatch, own(T, ops[::-1]))              # sorted by time inside
    data, notes = R.dataset_from_recording("b.mcap", BASE)
    assert data.t_s.size == 100 and data.speed_mps == pytest.approx(8.0, rel=1e-15)
    assert notes == ["b.mcap: the operating point changes at t = 10.100 s: the record is cut there "
                     "(100 of 200 samples fitted)"]
    # a first change just after the 1e-9 s tolerance is a change, not the start
    keep, start = R._cut(T, [(10.0 + 2e-9, {"speed_mpm": 480.0})], [], "c")
    assert start == {} and keep.sum() == 1
    keep, start = R._cut(T, [(10.0 + 0.9e-9, {"speed_mpm": 480.0})], [], "c")
    assert start == {"speed_mpm": 480.0} and keep.all()


def test_cut_directly():
    t = np.arange(10) * 0.1
    # changes at one time keep their order (the later one wins); exactly 1e-9 s is the start
    keep, start = R._cut(t, [(0.0, {"a": 1}), (0.0, {"a": 2}), (t[0] + 1e-9, {"b": 3})], [], "p")
    assert start == {"a": 2, "b": 3} and keep.all()
    notes = []
    keep, start = R._cut(t, [(0.5, {"a": 2}), (0.0, {"a": 1}), (0.3, {"a": 1}), (0.7, {"a": 3})], notes, "p")
    assert start == {"a": 1} and np.array_equal(keep, t < 0.5) and len(notes) == 1
    notes = []
    keep, start = R._cut(t, [(-1.0, {"a": 1}), (-0.5, {"b": 2})], notes, "p")
    assert start == {"a": 1, "b": 2} and keep.all() and notes == []
    # a key the start does not have is a change
    keep, start = R._cut(t, [(0.0, {"a": 1}), (0.25, {"b": 1})], notes, "p")
    assert keep.sum() == 3 and notes[-1] == ("p: the operating point changes at t = 0.250 s: the record is cut there "
                                             "(3 of 10 samples fitted)")


def test_operating_point():
    q = R._operating_point(BASE, {"speed_mpm": 600.0, "nominal_force_N": 5e4})
    assert q == {"speed_mps": 10.0, "thickness_m": BASE.thickness_m, "hold": "load", "nominal_force_N": 5e4,
                 "nominal_penetration_m": None}
    pen = BASE.replace(hold="penetration", nominal_penetration_m=2e-4)
    assert R._operating_point(pen, {}) == {"speed_mps": BASE.speed_mps, "thickness_m": BASE.thickness_m,
                                           "hold": "penetration", "nominal_force_N": None,
                                           "nominal_penetration_m": 2e-4}


def test_overrides_and_the_missing_speed(monkeypatch):
    patch_own(monkeypatch, own(T, [op(10.0, 480.0, force=N0)]))
    data, notes = R.dataset_from_recording("d.mcap", BASE, overrides={"speed_mpm": 450.0, "thickness_mm": 9.0})
    assert data.speed_mps == pytest.approx(7.5, rel=1e-15) and data.thickness_m == BASE.thickness_m
    assert notes == ["d.mcap: speed_mpm = 450 (given after '@') replaces the recorded 480"]
    # the same value: no note
    data, notes = R.dataset_from_recording("d.mcap", BASE, overrides={"speed_mpm": 480.0})
    assert notes == []
    # nothing recorded: the parameters' speed, said; an override: no such note
    patch_own(monkeypatch, own(T, []))
    data, notes = R.dataset_from_recording("e.mcap", BASE)
    assert notes == ["e.mcap: no speed recorded: fitted at 490 m/min (the parameters)"]
    assert data.speed_mps == BASE.speed_mps
    data, notes = R.dataset_from_recording("e.mcap", BASE, overrides={"speed_mpm": 300.0, "nominal_force_N": N0})
    assert notes == [] and data.speed_mps == pytest.approx(5.0, rel=1e-15) and data.nominal_force_N == N0
    # the recorded thickness is not taken (a flag gives it)
    patch_own(monkeypatch, own(T, [op(10.0, 480.0, force=N0, thickness_mm=3.0)]))
    assert R.dataset_from_recording("f.mcap", BASE)[0].thickness_m == BASE.thickness_m


@pytest.mark.parametrize("factor, ok", [(1.049, True), (0.951, True), (1.051, False), (0.949, False)])
def test_static_force_at_five_percent(monkeypatch, factor, ok):
    patch_own(monkeypatch, own(T, [op(10.0, 480.0, force=N0)], force_mean=factor * N0))
    if ok:
        assert R.dataset_from_recording("g.mcap", BASE)[0].quantities == ("x1", "x2", "force")
    else:
        mean = float(np.mean(own(T, [], force_mean=factor * N0).force_state))
        with pytest.raises(FitError) as exc:
            R.dataset_from_recording("g.mcap", BASE)
        assert str(exc.value) == (f"g.mcap: the recorded force averages {mean / 1e3:.4g} kN but the operating point's "
                                  f"static force N0 is 60 kN: give the load (--load TOPIC:FIELD, or --set "
                                  f"nominal_force_N={mean:.6g}), or check the force's unit")


def test_static_force_of_the_recorded_load(monkeypatch):
    """N0 is the recording's load (the start's), and only the kept samples are averaged."""
    rec = own(T, [op(10.0, 480.0, force=50e3), op(10.1, 480.0, force=60e3)], force_mean=50e3)
    rec.force_state[100:] = 60e3
    patch_own(monkeypatch, rec)
    data, notes = R.dataset_from_recording("h.mcap", BASE)
    assert data.nominal_force_N == 50e3 and data.t_s.size == 100


def test_penetration_hold_notes_the_mean_force(monkeypatch):
    pen = BASE.replace(hold="penetration", nominal_penetration_m=BASE.penetration_m)
    patch_own(monkeypatch, own(T, [op(10.0, 480.0, held="penetration")], force_mean=2 * N0))
    data, notes = R.dataset_from_recording("i.mcap", pen)
    mean = float(np.mean(data.signals["force"]))
    assert notes == [f"i.mcap: hold: penetration (δ0 = {pen.nominal_penetration_m * 1e3:g} mm): the recorded mean "
                     f"force {mean / 1e3:.4g} kN is N0 (the parameters' {pen.static_force_N / 1e3:.4g} kN); it fixes "
                     "the contact coefficient where that is free"]
    assert data.hold == "penetration" and data.nominal_penetration_m == pen.nominal_penetration_m


def test_own_recording_of_the_force_only(monkeypatch):
    rec = own(T, [op(10.0, 480.0, force=N0)], with_state=False)
    patch_own(monkeypatch, rec)
    data, _ = R.dataset_from_recording("j.mcap", BASE)
    assert data.quantities == ("force",) and np.array_equal(data.signals["force"], rec.force)
    rec.t_force = np.zeros(0)
    with pytest.raises(FitError, match=r"^j\.mcap: no nip signal to fit$"):
        R.dataset_from_recording("j.mcap", BASE)


def channel(role, t_s, value, origin_ns=0):
    return types.SimpleNamespace(role=role, t_ns=np.round(np.asarray(t_s) * 1e9).astype(np.int64) + origin_ns,
                                 value=value, ref=f"/{role}:data")


def plant(t, channels, derivative=0, force=None, force_t=None, signal="x1", value=None, changes=(), origin_ns=0):
    return types.SimpleNamespace(notes=["n"], chosen=["c"], t_s=t, derivative=derivative, channels=channels,
                                 origin_ns=origin_ns, sample_rate_Hz=1000.0, force=force,
                                 force_t_s=t if force_t is None else force_t, signal=signal, value=value,
                                 op_changes=list(changes))


def patch_plant(monkeypatch, ps):
    """The reader replaced: it returns ``ps`` for any path and selection and records them."""
    asked = []
    monkeypatch.setattr(nip_twin.bags.selection, "load_selection", lambda path, sel: asked.append((path, sel)) or ps)
    return asked


def test_plant_channels(monkeypatch):
    t = np.arange(200) * 1e-3
    x = np.sin(t)
    origin = 5_000_000_000
    ps = plant(t, [channel("x1", t, x, origin), channel("x2", t + 0.2e-3, 2 * x, origin)], derivative=2,
               force=N0 + x, changes=[(0.0, {"speed_mpm": 480.0})], origin_ns=origin)
    asked = patch_plant(monkeypatch, ps)
    data, notes = R.dataset_from_recording("k.mcap", BASE, selection="sel")
    assert asked == [("k.mcap", "sel")]
    # accelerations a1, a2 (within a quarter sample of the stamps), and the force
    assert data.quantities == ("a1", "a2", "force") and np.array_equal(data.signals["a2"], 2 * x)
    assert notes == ["n", "c"] and data.speed_mps == pytest.approx(8.0, rel=1e-15)
    # a channel 0.3 sample off its stamps is not fitted, and said
    ps.channels[1] = channel("x2", t + 0.3e-3, 2 * x, origin)
    ps.derivative = 1
    data, notes = R.dataset_from_recording("k.mcap", BASE, selection="sel")
    assert data.quantities == ("v1", "force") and notes[-1] == "/x2:data: not on the analysed signal's stamps: not fitted"
    ps.channels[1] = channel("x2", t[:-1], 2 * x[:-1], origin)
    assert R.dataset_from_recording("k.mcap", BASE, selection="sel")[0].quantities == ("v1", "force")


def test_plant_roll_2_only_and_the_force_within_a_quarter_sample(monkeypatch):
    t = np.arange(200) * 1e-3
    x = np.sin(t)
    patch_plant(monkeypatch, plant(t, [channel("x2", t, x)], force=N0 + x, force_t=t + 0.2e-3))
    data, notes = R.dataset_from_recording("o.mcap", BASE, selection="sel")
    assert data.quantities == ("x2", "force")


def test_static_force_at_exactly_five_percent():
    """|mean − N0| ≤ 0.05 N0: a constant 63 kN is accepted (5 % of N0 to rounding: the
    default's N0 is 60000.00000000004 N, and no float force lies exactly 5 % from it)."""
    R._check_force_level("p", np.full(50, 63e3), BASE, [])
    with pytest.raises(FitError):
        R._check_force_level("p", np.full(50, 63.001e3), BASE, [])


def test_plant_force_off_the_stamps(monkeypatch):
    t = np.arange(200) * 1e-3
    x = np.sin(t)
    ps = plant(t, [channel("x1", t, x)], force=N0 + x, force_t=t + 0.3e-3)
    patch_plant(monkeypatch, ps)
    data, notes = R.dataset_from_recording("l.mcap", BASE, selection="sel")
    assert data.quantities == ("x1",)
    assert "the force is not on the displacements' stamps: not fitted (only the displacements)" in notes
    # the force alone, on its own stamps (from 0.1 s: the dataset's clock starts at its first)
    ps.channels, ps.force_t_s = [], 0.1 + np.arange(150) * 1e-3
    ps.force = N0 + np.cos(ps.force_t_s)
    data, notes = R.dataset_from_recording("l.mcap", BASE, selection="sel")
    assert data.quantities == ("force",) and data.t_s.size == 150 and data.t_s[0] == 0.0
    assert np.array_equal(data.signals["force"], ps.force)
    # the force on the stamps but of another length: a second stamps test
    ps.channels, ps.force_t_s, ps.force = [channel("x1", t, x)], t[:-1], N0 + x[:-1]
    assert R.dataset_from_recording("l.mcap", BASE, selection="sel")[0].quantities == ("x1",)


def test_plant_difference_signal(monkeypatch):
    t = np.arange(200) * 1e-3
    y = np.cos(t)
    ps = plant(t, [], signal="x1_minus_x2", value=y)
    patch_plant(monkeypatch, ps)
    data, _ = R.dataset_from_recording("m.mcap", BASE, selection="sel")
    assert data.quantities == ("y",) and np.array_equal(data.signals["y"], y)
    for derivative, signal in ((1, "x1_minus_x2"), (0, "x1")):
        ps.derivative, ps.signal = derivative, signal
        with pytest.raises(FitError, match="no signals"):
            R.dataset_from_recording("m.mcap", BASE, selection="sel")
