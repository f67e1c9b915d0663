"""Replay of a recording against the twin (``nip-twin replay``; docs/bags.md "Offline replay
against the twin"): one package, one code path for the project's own recordings and for
plant recordings read by a selection.

* :mod:`.measure` -- what the record says on its own (noise, envelope, linear phase, growth
  rate, frequency, regime); never the twin's prediction;
* :mod:`.sync` -- the twin kept synchronised with the record (restarted from the recorded
  history every revolution, one revolution ahead: the innovation) and the free-running twin;
* :mod:`.live` -- the same innovation on a stream of samples (the monitor node's hook);
* :mod:`.run` -- the replay: a record in, a :class:`~.report.ReplayReport` out;
* :mod:`.report` -- the report and its text (one line per quantity);
* :mod:`.figures` -- the figure and the residuals table of ``nip-twin replay --plot/--table``.

The names below are imported on first use, so that the monitor node's ``replay.live`` does
not load the bag reader.
"""

__all__ = ["ReplayReport", "format_report", "prediction_fields", "replay_plant", "replay_recording",
           "replay_signals", "signals_from_recording"]

_HOME = {"ReplayReport": "report", "format_report": "report", "prediction_fields": "report",
         "replay_plant": "run", "replay_recording": "run", "replay_signals": "run",
         "signals_from_recording": "run"}


def __getattr__(name):
    if name in _HOME:
        import importlib

        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
