"""What is in a recording (``nip-twin inspect BAG``): topics, types, counts, rates, every
numeric field with its range and whether it oscillates in the nip-mode band, and a
suggested selection for ``nip-twin replay``.

The suggestion (:func:`suggest`) is a guess from types, field names and magnitudes, and
says so: a force is a field named ``force`` (or of a ``Wrench`` type) that oscillates; the
displacements the oscillating fields of other types (two fields of one topic or one field
of two topics: x1, x2), accelerations the oscillating ``linear_acceleration`` fields; the
speed and load low-rate scalars named so (or a bare ``data`` of a topic named so). Units are
guessed from the magnitudes (a force mean ≥ 1000: N, else kN; a displacement spread < 1e-3:
m, < 1: mm, else µm; a speed mean > 50: m/min, else m/s).
"""

from __future__ import annotations

import math

from ..signal_checks import phase_correlation, phase_problem
from .fields import BAND_HZ, collect, field_stats, read_topic
from .reader import BagReader
from .schema import Decoder

__all__ = ["inspect_recording", "suggest", "format_inspection"]


def inspect_recording(path, band_Hz=BAND_HZ) -> dict:
    """Topics of the recording at ``path`` with their numeric fields' statistics (JSON-ready),
    plus ``suggestion`` (:func:`suggest`)."""
    reader = BagReader(path)
    raw = collect(reader)
    chans = reader.channels
    dec = Decoder(path, reader.channels)
    topics, arrays = {}, {}
    for name in sorted(chans):
        ch = chans[name]
        entry = {"type": ch.msgtype, "count": ch.count}
        try:
            arr = read_topic(reader, dec, name, messages=raw.get(name, []))
        except Exception as exc:  # noqa: BLE001 - a topic that cannot be decoded is listed as such
            entry.update(time_source=None, rate_Hz=None, duration_s=None, fields={},
                         problem=f"{type(exc).__name__}: {exc}")
            topics[name] = entry
            continue
        rate = arr.rate_Hz()
        span = (int(arr.t_ns.max()) - int(arr.t_ns.min())) * 1e-9 if arr.count else 0.0
        entry.update(time_source=arr.time_source, rate_Hz=None if not math.isfinite(rate) else rate,
                     duration_s=span, fields=field_stats(arr, band_Hz))
        topics[name] = entry
        arrays[name] = arr
    out = {"path": str(path), "band_Hz": list(band_Hz), "topics": topics,
           "problems": list(dict.fromkeys(reader.problems))}
    out["suggestion"] = sug = suggest(out)
    _sign_of_x2(sug, arrays, str(path))
    return out


def _sign_of_x2(sug: dict, arrays: dict, path: str) -> None:
    """Suggest x2 negated (``TOPIC:-FIELD``) where the suggested x1 and x2 move in phase: the
    nip mode moves the rolls against each other (e.g. roll 2's accelerometer mounted the other
    way round), and x1 − x2 as suggested would cancel it (:func:`nip_twin.signal_checks.phase_problem`)."""
    flags = sug["flags"]
    if "--x1" not in flags or "--x2" not in flags:
        return
    (t1, f1), (t2, f2) = (flags[k].split(":", 1) for k in ("--x1", "--x2"))
    a1, a2 = arrays.get(t1), arrays.get(t2)
    if a1 is None or a2 is None or f1 not in a1.fields or f2 not in a2.fields:
        return
    r = phase_correlation(a1.t_ns * 1e-9, a1.fields[f1], a2.t_ns * 1e-9, a2.fields[f2])
    text = phase_problem(flags["--x1"], flags["--x2"], r)
    if text:
        flags["--x2"] = f"{t2}:-{f2}"
        sug["why"].append(text + ": suggested so")
        sug["command"] = " ".join(["nip-twin replay", path] + [f"{k} {v}" for k, v in flags.items()])


def _unit_force(mean):
    return "N" if abs(mean) >= 1000.0 else "kN"


def _unit_disp(std):
    return "m" if std < 1e-3 else "mm" if std < 1.0 else "um"


def suggest(info: dict) -> dict:
    """A replay selection from an :func:`inspect_recording` result: ``flags`` (name ->
    value), ``command`` (the ``nip-twin replay`` line) and ``why`` (one line per choice)."""
    force, disp, acc, speed, load, why = [], [], [], None, None, []
    for topic, e in info["topics"].items():
        typ = e["type"] or ""
        for f, s in e.get("fields", {}).items():
            low = f.lower()
            if s["oscillates"]:
                if "force" in low or "wrench" in typ.lower():
                    force.append((s["band_share"], topic, f, s))
                elif "linear_acceleration" in low or "accel" in low:
                    acc.append((topic, f, s))
                elif "torque" not in low and "angular" not in low and "orientation" not in low:
                    disp.append((topic, f, s))
            elif (e.get("rate_Hz") or 0) <= 50.0 and not f.endswith("]") and s["mean"] is not None:
                name = f"{topic} {f}".lower()
                if "speed" in name or "velocity" in name:
                    speed = speed or (topic, f, s)
                elif "load" in name or "force" in name:
                    load = load or (topic, f, s)
    flags = {}
    if len(disp) >= 2:
        (t1, f1, s1), (t2, f2, s2) = sorted(disp[:2])
        flags.update({"--x1": f"{t1}:{f1}", "--x2": f"{t2}:{f2}", "--unit": _unit_disp(max(s1["std"], s2["std"]))})
        why.append(f"displacements: {t1}:{f1} (x1) and {t2}:{f2} (x2) oscillate in the band; unit guessed "
                   "from their spread")
    elif disp:
        t1, f1, s1 = disp[0]
        flags.update({"--x1": f"{t1}:{f1}", "--unit": _unit_disp(s1["std"])})
        why.append(f"displacement: {t1}:{f1} oscillates in the band (as x1); unit guessed from its spread")
    elif acc and not force:
        a = sorted(acc)[:2]
        flags["--x1"] = f"{a[0][0]}:{a[0][1]}"
        if len(a) > 1:
            flags["--x2"] = f"{a[1][0]}:{a[1][1]}"
        flags["--unit"] = "g"
        why.append("accelerations: " + ", ".join(f"{t}:{f}" for t, f, _ in a) + " oscillate in the band; "
                   "unit g or m/s^2 (check the sensor), a sensor mounted the other way is TOPIC:-FIELD")
    if force:
        _, t, f, s = max(force)
        flags.update({"--force": f"{t}:{f}", "--force-unit": _unit_force(s["mean"])})
        why.append(f"force: {t}:{f} oscillates in the band; unit guessed from its mean {s['mean']:.4g}")
    for key, hit, unit in (("--speed", speed, lambda s: "m/min" if s["mean"] > 50 else "m/s"),
                           ("--load", load, lambda s: _unit_force(s["mean"]))):
        if hit:
            flags.update({key: f"{hit[0]}:{hit[1]}", f"{key}-unit": unit(hit[2])})
            why.append(f"{key[2:]}: {hit[0]}:{hit[1]} (low rate, named so); unit guessed from its mean "
                       f"{hit[2]['mean']:.4g}")
    if not any(k in flags for k in ("--x1", "--force")):
        why.append("no field oscillates in the band: nothing to suggest")
    cmd = " ".join(["nip-twin replay", str(info["path"])] + [f"{k} {v}" for k, v in flags.items()])
    return {"flags": flags, "command": cmd if flags else "", "why": why}


def format_inspection(info: dict) -> str:
    """The text of ``nip-twin inspect``."""
    g = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    lines = [f"{info['path']}: {len(info['topics'])} topic(s); band {info['band_Hz'][0]:g}-{info['band_Hz'][1]:g} Hz"]
    for name, e in info["topics"].items():
        lines.append(f"{name}  {e['type']}  {e['count']} messages, {g(e.get('rate_Hz'))} Hz "
                     f"({e.get('time_source') or '?'} times), {g(e.get('duration_s'))} s")
        if e.get("problem"):
            lines.append(f"    cannot decode: {e['problem']}")
        for f, s in e["fields"].items():
            share = "" if s["band_share"] is None else f"  band {100 * s['band_share']:.0f} %"
            lines.append(f"    {f:32s} min {g(s['min'])}  max {g(s['max'])}  mean {g(s['mean'])}  "
                         f"std {g(s['std'])}{share}{'  OSCILLATES' if s['oscillates'] else ''}"
                         + (f"  {s['non_finite']} non-finite" if s["non_finite"] else ""))
    for p in info["problems"]:
        lines.append(f"problem: {p}")
    sug = info["suggestion"]
    lines += [f"suggestion ({'; '.join(sug['why'])}):", f"  {sug['command'] or '(none)'}"]
    return "\n".join(lines)
