"""Replay of a recording against the twin (``nip-twin replay``; docs/bags.md "Offline replay
against the twin"): one package, one code path for the project's own recordings and for
plant recordings read by a selection.

* :mod:`.measure` -- what the record says on its own (noise, envelope, linear phase, growth
  rate, frequency, regime); never the twin's prediction;
* :mod:`.sync` -- the twin kept synchronised with the record (restarted from the recorded
  history every revolution, one revolution ahead: the innovation) and the free-running twin;
* :mod:`.run` -- the replay: a record in, a :class:`~.report.ReplayReport` out;
* :mod:`.report` -- the report and its text (one line per quantity);
* :mod:`.figures` -- the figure and the residuals table of ``nip-twin replay --plot/--table``.
"""

from .report import ReplayReport, format_report, prediction_fields
from .run import replay_plant, replay_recording, replay_signals, signals_from_recording

__all__ = ["ReplayReport", "format_report", "prediction_fields", "replay_plant", "replay_recording",
           "replay_signals", "signals_from_recording"]
